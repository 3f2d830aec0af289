//! Review times: ISO 8601 UTC to the second (`2026-12-13T09:30:00Z`), the one form
//! `reviewed_at` and the audit log store.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A UTC time to the second that can only hold a plausible `YYYY-MM-DDTHH:MM:SSZ`. Stored as
/// its text, so that what a reviewer typed is recorded byte for byte.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Timestamp(String);

impl Timestamp {
    /// Checks `text`: the shape `YYYY-MM-DDTHH:MM:SSZ`, month 1–12, day 1–31, hour < 24,
    /// minute < 60, second < 61 (a leap second).
    pub fn parse(text: &str) -> Result<Timestamp, String> {
        let b = text.as_bytes();
        let digits = |r: std::ops::Range<usize>| -> Option<u32> {
            let part = text.get(r)?;
            part.bytes()
                .all(|c| c.is_ascii_digit())
                .then(|| part.parse().ok())?
        };
        let shape = b.len() == 20
            && b[4] == b'-'
            && b[7] == b'-'
            && b[10] == b'T'
            && b[13] == b':'
            && b[16] == b':'
            && b[19] == b'Z';
        let ok = shape
            && digits(0..4).is_some()
            && digits(5..7).is_some_and(|m| (1..=12).contains(&m))
            && digits(8..10).is_some_and(|d| (1..=31).contains(&d))
            && digits(11..13).is_some_and(|h| h < 24)
            && digits(14..16).is_some_and(|m| m < 60)
            && digits(17..19).is_some_and(|s| s < 61);
        if ok {
            Ok(Timestamp(text.to_string()))
        } else {
            Err(format!(
                "`{text}` is not an ISO 8601 UTC time like 2026-12-13T09:30:00Z"
            ))
        }
    }

    /// The current time, to the second.
    pub fn now() -> Timestamp {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs() as i64);
        Timestamp::from_unix(secs)
    }

    /// The time `secs` seconds after 1970-01-01T00:00:00Z (Howard Hinnant's days-from-civil
    /// algorithm run backwards, so that no date library is needed for one timestamp).
    pub fn from_unix(secs: i64) -> Timestamp {
        let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
        let z = days + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z - era * 146_097;
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = doy - (153 * mp + 2) / 5 + 1;
        let month = if mp < 10 { mp + 3 } else { mp - 9 };
        let year = yoe + era * 400 + i64::from(month <= 2);
        Timestamp(format!(
            "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
            rem / 3600,
            (rem / 60) % 60,
            rem % 60
        ))
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl TryFrom<String> for Timestamp {
    type Error = String;
    fn try_from(text: String) -> Result<Timestamp, String> {
        Timestamp::parse(&text)
    }
}

impl From<Timestamp> for String {
    fn from(t: Timestamp) -> String {
        t.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_instants_print_as_the_calendar_says() {
        // Values from `date -u -d @SECS +%Y-%m-%dT%H:%M:%SZ`.
        for (secs, text) in [
            (0, "1970-01-01T00:00:00Z"),
            (951_782_400, "2000-02-29T00:00:00Z"),
            (1_797_154_200, "2026-12-13T09:30:00Z"),
            (4_107_542_399, "2100-02-28T23:59:59Z"),
            (-1, "1969-12-31T23:59:59Z"),
        ] {
            assert_eq!(Timestamp::from_unix(secs).as_str(), text, "{secs}");
            assert_eq!(Timestamp::parse(text).unwrap().as_str(), text);
        }
    }

    #[test]
    fn implausible_times_are_refused() {
        for bad in [
            "2026-13-01T00:00:00Z",
            "2026-12-00T00:00:00Z",
            "2026-12-13T24:00:00Z",
            "2026-12-13T09:60:00Z",
            "2026-12-13 09:30:00Z",
            "2026-12-13T09:30:00",
            "2026-12-13T09:30:00+01:00",
            "yesterday",
            "",
        ] {
            let err = Timestamp::parse(bad).unwrap_err();
            assert!(err.contains("ISO 8601"), "{bad}: {err}");
        }
        let json: Result<Timestamp, _> = serde_json::from_str("\"2026-02-30T25:00:00Z\"");
        assert!(json.is_err(), "a stored time is checked on read too");
    }
}
