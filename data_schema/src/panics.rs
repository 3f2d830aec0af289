//! Panics of a library we call, turned into errors. polars-parquet 0.55 panics on many corrupt
//! files (a Thrift field of the wrong type, an offset past a buffer, an `unwrap` on a bad
//! length: the fuzz target for Parquet tables found all three in 10⁴ inputs), and tract panics
//! on some broken ONNX graphs. A user's corrupt file is an error naming it, not a crash, so
//! such calls run inside [`catching`].
//!
//! The panic hook stays the process's own: one hook is installed once, which stays silent for a
//! panic inside [`catching`] on the same thread and hands every other panic to the hook that
//! was there before. Swapping hooks around each call would race between threads reading pieces
//! in parallel. (A hook someone sets later replaces this one: panics inside [`catching`] are
//! then still caught, only printed.)

use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    /// Whether this thread is inside [`catching`].
    static CATCHING: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f`; a panic inside it comes back as `Err` with the panic's message, unprinted.
pub fn catching<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let earlier = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !CATCHING.with(Cell::get) {
                earlier(info);
            }
        }));
    });
    let was = CATCHING.with(|c| c.replace(true));
    let outcome = panic::catch_unwind(AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(was));
    outcome.map_err(|panic| {
        panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "no message".into())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_inside_is_an_error_and_outside_still_a_panic() {
        assert_eq!(catching(|| 7), Ok(7));
        assert_eq!(
            catching(|| -> u8 { panic!("bad length {}", 3) }),
            Err("bad length 3".to_string())
        );
        let nested = catching(|| catching(|| -> () { panic!("inner") }));
        assert_eq!(nested, Ok(Err("inner".to_string())));
        assert!(std::panic::catch_unwind(|| -> () { panic!("outside") }).is_err());
        // From other threads at once: each is caught on its own.
        let handles: Vec<_> = (0..4)
            .map(|i| std::thread::spawn(move || catching(move || -> () { panic!("t{i}") })))
            .collect();
        for (i, h) in handles.into_iter().enumerate() {
            assert_eq!(h.join().unwrap(), Err(format!("t{i}")));
        }
    }
}
