//! Standard output, for people and for programs, that never panics: `println!` panics when the
//! reader has gone (`tipiano … | head`) or the disk is full (`> /dev/full`).
//!
//! A closed pipe is a quiet normal end: the reader took what it wanted, so the rest of the
//! output is dropped and the command finishes its work as if nothing happened (stopping
//! half-way through writing a dataset would be worse than printing to nobody). Any other
//! failure to write — a full disk, an I/O error — drops the rest of the output too, and `main`
//! ends with an error that says the command's work was done but its report was lost.

use std::fmt;
use std::io::{self, Write};
use std::sync::Mutex;

/// Whether output still goes out, and why not.
enum State {
    Open,
    /// The reader closed the pipe.
    Closed,
    /// Writing failed; the error as the user will see it.
    Failed(String),
}

static STATE: Mutex<State> = Mutex::new(State::Open);

/// `println!`, through [`line`].
macro_rules! outln {
    () => {
        $crate::output::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::output::line(format_args!($($arg)*))
    };
}
pub(crate) use outln;

/// Writes one line to standard output, or drops it once output has stopped.
pub fn line(args: fmt::Arguments) {
    let mut state = STATE
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if !matches!(*state, State::Open) {
        return;
    }
    let mut out = io::stdout().lock();
    let written = out.write_fmt(args).and_then(|()| out.write_all(b"\n"));
    if let Err(e) = written {
        *state = stopped_by(e);
    }
}

fn stopped_by(e: io::Error) -> State {
    if e.kind() == io::ErrorKind::BrokenPipe {
        State::Closed
    } else {
        State::Failed(e.to_string())
    }
}

/// Flushes standard output and says how output ended: `Err` with the message when writing
/// failed other than by a closed pipe.
pub fn finish() -> Result<(), String> {
    let mut state = STATE
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if matches!(*state, State::Open)
        && let Err(e) = io::stdout().flush()
    {
        *state = stopped_by(e);
    }
    match &*state {
        State::Open | State::Closed => Ok(()),
        State::Failed(e) => Err(format!(
            "standard output: {e}: the command finished, but what it printed was lost"
        )),
    }
}

/// A figure in a table for people: `value` to `digits` decimals, or `–` where there is none.
pub fn figure(value: Option<f64>, digits: usize) -> String {
    value.map_or("–".into(), |v| format!("{v:.digits$}"))
}
