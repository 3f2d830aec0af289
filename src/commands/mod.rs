//! One module per subcommand group.

use crate::output::outln;
pub mod annot;
pub mod corpus;
pub mod dataset;
pub mod demo;
pub mod import;
pub mod metrics;
pub mod piano;
pub mod prior;
pub mod split;
pub mod synth;
pub mod view;

use data_schema::{Missing, Setting};

/// What a command returns: any error is printed and turns into exit code 1.
pub type CommandResult = Result<(), Box<dyn std::error::Error>>;

/// What to run to make the table an error says is missing, or which flag makes the choice an
/// error turns on, when that is the problem: library errors say what is wrong, the command
/// line says which command or flag mends it.
pub fn hint(error: &(dyn std::error::Error + 'static)) -> Option<&'static str> {
    let mut cause = Some(error);
    while let Some(e) = cause {
        if let Some(data) = e.downcast_ref::<data_schema::DataError>() {
            if let Some(missing) = data.missing_table() {
                return Some(match missing {
                    Missing::Splits => "run `tipiano split` first",
                    Missing::Fingering => {
                        "run `tipiano annot extract` first, or choose a fingering the dataset has"
                    }
                    Missing::Prior => "run `tipiano prior build` first",
                });
            }
            if let Some(setting) = data.setting() {
                return Some(flag_for(setting));
            }
        }
        cause = e.source();
    }
    None
}

/// The flag that makes `setting`'s choice, in words.
fn flag_for(setting: Setting) -> &'static str {
    match setting {
        Setting::Force => "--force replaces it",
        Setting::AllowLeakage => "--allow-leakage scores them all the same, knowingly",
        Setting::Stage => "--stage 2, 3 or 4 runs the networks",
        Setting::Pieces => "--pieces names the release's pieces to import (see its folders)",
        Setting::SkipPlausibility => "--skip-plausibility imports them anyway",
        Setting::Motion => {
            "--motion captured, truth, synthesized or a folder chooses the motion read"
        }
    }
}

/// Claims `path` as the file `command` writes, replaced only with `--force` and never one of
/// a dataset's own ([`data_schema::durable::output`]): held until the file is written.
pub fn claim_file(
    path: &std::path::Path,
    force: bool,
    command: &str,
) -> Result<data_schema::durable::output::Claim, data_schema::DataError> {
    data_schema::durable::output::claim(
        path,
        data_schema::durable::output::Output::File,
        force,
        command,
    )
}

/// Prints `value` as pretty JSON on standard output, every object's keys in alphabetical order
/// (through `serde_json::Value`, whose maps are sorted): one rule for every command, so that a
/// field added to a report never reorders the others.
pub fn print_json(value: &impl serde::Serialize) -> CommandResult {
    let value = serde_json::to_value(value)?;
    outln!("{}", serde_json::to_string_pretty(&value)?);
    Ok(())
}

/// A progress bar over `total` pieces, labelled `prefix` (drawn on standard error, hidden when
/// that is not a terminal).
pub fn pieces_bar(prefix: &'static str, total: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} pieces, {elapsed} (eta {eta})",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix);
    bar
}

/// `--motion` (and the motions `metrics compare` takes): `captured`, `truth`, `synthesized`, or
/// a folder that exists, so that a misspelt name is an error here and not a folder looked for.
pub fn parse_motion(text: &str) -> Result<data_schema::dataset::MotionSource, String> {
    use data_schema::dataset::MotionSource;
    match MotionSource::parse(text) {
        MotionSource::Dir(dir) if !dir.is_dir() => Err(format!(
            "`{text}` is not captured, truth, synthesized or a folder that exists"
        )),
        source => Ok(source),
    }
}

/// `--piece` / `--pieces`: a piece id as the dataset's tables hold it.
pub fn parse_piece(text: &str) -> Result<data_schema::PieceId, String> {
    data_schema::PieceId::new(text)
}

/// `--split`: train, val or test.
pub fn parse_split(text: &str) -> Result<data_schema::tables::splits::Split, String> {
    data_schema::tables::splits::Split::parse(text)
        .ok_or_else(|| format!("`{text}` is not train, val or test"))
}

/// `--fingering` / `--source`: best, human, rule or truth.
pub fn parse_choice(text: &str) -> Result<data_schema::tables::fingering::Choice, String> {
    data_schema::tables::fingering::Choice::parse(text)
        .ok_or_else(|| format!("`{text}` is not best, human, rule or truth"))
}

/// `--pass`: r1, r2 or r3.
pub fn parse_pass(text: &str) -> Result<data_schema::tables::fingering::ReviewPass, String> {
    data_schema::tables::fingering::ReviewPass::parse(text)
        .ok_or_else(|| format!("`{text}` is not r1, r2 or r3"))
}

/// Says that `dataset`'s key contact was judged against the standard keyboard, where it was:
/// right only for a piano of standard dimensions, and never to be assumed silently.
pub fn say_piano(dataset: &std::path::Path, piano: data_schema::dataset::PianoSource) {
    if piano == data_schema::dataset::PianoSource::Standard {
        outln!(
            "warning: {} has no piano/ folder: key contact was judged against the standard keyboard \
             (add the piano's key meshes there, or `tipiano piano mesh --dataset {}` to record the standard ones)",
            dataset.display(),
            dataset.display()
        );
    }
}
