//! One module per subcommand group.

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

/// What a command returns: any error is printed and turns into exit code 1.
pub type CommandResult = Result<(), Box<dyn std::error::Error>>;

/// Prints `value` as pretty JSON on standard output.
pub fn print_json(value: &impl serde::Serialize) -> CommandResult {
    println!("{}", serde_json::to_string_pretty(value)?);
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
