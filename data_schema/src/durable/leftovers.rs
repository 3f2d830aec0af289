//! Leftovers of a killed run, swept by the next one. A process killed with SIGKILL (or SIGTERM:
//! destructors do not run) leaves the temporary file of an atomic write or the staging folder
//! of a dataset behind. Each such name says who made it — `{prefix}{pid}-{space}-{random}{suffix}`,
//! the process id and where that id means something (the machine's boot id and the pid
//! namespace) — so the next run that writes in the same folder removes exactly those whose
//! maker is gone: never a name of another form (a user's file), never one of a process still
//! running (a concurrent writer, or this process's other threads). A name from another space
//! was made on another machine (a shared folder), in another container or before a reboot: it
//! is swept only once a day old, since whether its maker runs cannot be told from here.
//!
//! All of it is read from `/proc`; where there is none (not Linux) nothing is swept, which is
//! the safe side.

use std::path::Path;
use std::sync::OnceLock;
use std::time::Duration;

/// How old a leftover from another process space must be to be swept.
const FOREIGN_AGE: Duration = Duration::from_secs(24 * 3600);

/// The part of a leftover's name that names its maker: `{pid}-{space}-`, or `{pid}--` where
/// the process space cannot be read.
pub(crate) fn tag() -> String {
    format!("{}-{}-", std::process::id(), space().unwrap_or_default())
}

/// Where process ids mean what `/proc` says: the first 8 characters of the machine's boot id
/// and the inode of this process's pid namespace (a container sharing the folder has the same
/// boot id but its own pids). Read once: it cannot change while the process runs, and every
/// atomic write asks for it.
fn space() -> Option<String> {
    static SPACE: OnceLock<Option<String>> = OnceLock::new();
    SPACE
        .get_or_init(|| {
            let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").ok()?;
            let boot: String = boot
                .trim()
                .chars()
                .filter(char::is_ascii_hexdigit)
                .take(8)
                .collect();
            let namespace = std::fs::read_link("/proc/self/ns/pid").ok()?;
            let inode: String = namespace
                .to_string_lossy()
                .chars()
                .filter(char::is_ascii_digit)
                .collect();
            Some(format!("{boot}x{inode}"))
        })
        .clone()
}

/// Removes from `dir` the files and folders named `{prefix}{pid}-{space}-…{suffix}` whose
/// maker is gone (see the module's doc). Best effort: what cannot be read or removed stays.
pub(crate) fn sweep(dir: &Path, prefix: &str, suffix: &str) {
    let (Ok(entries), Some(this_space)) = (std::fs::read_dir(dir), space()) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some((pid, space)) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|n| n.strip_suffix(suffix))
            .and_then(|n| {
                let mut parts = n.splitn(3, '-');
                let pid = parts.next()?.parse::<u32>().ok()?;
                let space = parts.next()?;
                parts.next()?;
                Some((pid, space.to_string()))
            })
        else {
            continue;
        };
        let gone = if space == this_space {
            pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists()
        } else {
            entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > FOREIGN_AGE)
        };
        if !gone {
            continue;
        }
        let path = entry.path();
        let _ = match entry.file_type() {
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(&path),
            Ok(_) => std::fs::remove_file(&path),
            Err(_) => continue,
        };
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// The id of a process that ran and has ended.
    fn ended_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn only_our_naming_of_ended_processes_is_swept() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut running = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let dead = ended_pid();
        let b = space().unwrap();
        let other = format!("{b}0"); // another pid namespace on this machine
        let swept = [
            format!(".table.csv.{dead}-{b}-aB3xYz.tmp"), // a killed run's
            format!(".table.csv.{dead}-{other}-Old111.tmp"), // another space's, two days old
        ];
        let kept = [
            format!(".table.csv.{}-{b}-aB3xYz.tmp", running.id()), // a running writer's
            format!(".table.csv.{}aB3xYz.tmp", tag()),             // this process's
            format!(".table.csv.{dead}-{other}-aB3xYz.tmp"),       // another space's, new
            ".table.csv.aB3xYz.tmp".to_string(),                   // no maker named
            format!("table.csv.{dead}-{b}-aB3xYz.tmp"),            // not hidden
            format!(".table.csv.{dead}-{b}-notes"),                // another suffix
        ];
        for n in swept.iter().chain(&kept) {
            std::fs::write(d.join(n), b"x").unwrap();
        }
        let two_days_ago = std::time::SystemTime::now() - 2 * FOREIGN_AGE;
        std::fs::File::options()
            .write(true)
            .open(d.join(&swept[1]))
            .and_then(|f| f.set_modified(two_days_ago))
            .unwrap();
        let staging = d.join(format!(".tipiano-staging-{dead}-{b}-Qw12"));
        std::fs::create_dir(&staging).unwrap();
        std::fs::write(staging.join("f"), b"x").unwrap();
        sweep(d, ".table.csv.", ".tmp");
        sweep(d, ".tipiano-staging-", "");
        running.kill().unwrap();
        running.wait().unwrap();
        let mut left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        left.sort();
        let mut kept = kept.to_vec();
        kept.sort();
        assert_eq!(left, kept);
    }
}
