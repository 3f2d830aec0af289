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

use data_schema::Missing;

/// What a command returns: any error is printed and turns into exit code 1.
pub type CommandResult = Result<(), Box<dyn std::error::Error>>;

/// What to run to make the table an error says is missing, when that is the problem: library
/// errors say what is wrong, the command line says which command mends it.
pub fn hint(error: &(dyn std::error::Error + 'static)) -> Option<&'static str> {
    let mut cause = Some(error);
    while let Some(e) = cause {
        if let Some(missing) = e
            .downcast_ref::<data_schema::DataError>()
            .and_then(data_schema::DataError::missing_table)
        {
            return Some(match missing {
                Missing::Splits => "run `tipiano split` first",
                Missing::Fingering => {
                    "run `tipiano annot extract` first, or choose a fingering the dataset has"
                }
                Missing::Prior => "run `tipiano prior build` first",
            });
        }
        cause = e.source();
    }
    None
}

/// Claims `path` as the file `command` writes, replaced only with `--force` and never one of
/// a dataset's own ([`data_schema::output`]): held until the file is written.
pub fn claim_file(
    path: &std::path::Path,
    force: bool,
    command: &str,
) -> Result<data_schema::output::Claim, data_schema::DataError> {
    data_schema::output::claim(path, data_schema::output::Output::File, force, command)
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
