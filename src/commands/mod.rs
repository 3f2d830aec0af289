//! One module per subcommand group.

pub mod corpus;
pub mod dataset;
pub mod import;
pub mod metrics;
pub mod piano;

/// What a command returns: any error is printed and turns into exit code 1.
pub type CommandResult = Result<(), Box<dyn std::error::Error>>;

/// Prints `value` as pretty JSON on standard output.
pub fn print_json(value: &impl serde::Serialize) -> CommandResult {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}
