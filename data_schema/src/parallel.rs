//! Piece-level parallelism that stays inside its memory budget.
//!
//! Commands work piece by piece, two or more pieces at a time. They must not use rayon's global
//! pool for that: every Parquet read and write goes through polars, which runs on its own rayon
//! pool, and a rayon worker that waits on another pool steals more work from its own meanwhile.
//! Each piece then starts the next one while it waits for its file, until every piece of the
//! corpus is in memory at once (measured: 3.8 GB for the 153-piece corpus instead of a few
//! hundred MB). Plain scoped threads block while they wait, so at most one piece per thread is
//! ever in flight.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` applied to every item, on as many threads as the machine has cores (at most one per
/// item), results in input order. Stops handing out items after the first error and returns
/// the error of the lowest-numbered failing item among those run.
pub fn map_pieces<T: Sync, R: Send, E: Send>(
    items: &[T],
    f: impl Fn(&T) -> Result<R, E> + Sync,
) -> Result<Vec<R>, E> {
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(items.len())
        .max(1);
    let next = AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<R, E>>>> =
        Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let result = f(item);
                    if result.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    results.lock().expect("no thread panics holding it")[i] = Some(result);
                }
            });
        }
    });
    let mut out = Vec::with_capacity(items.len());
    for result in results.into_inner().expect("threads have finished") {
        match result {
            Some(r) => out.push(r?),
            None => break, // not run: an earlier item failed
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_input_order_and_errors_surface() {
        let items: Vec<u32> = (0..100).collect();
        let doubled = map_pieces(&items, |&x| Ok::<_, String>(x * 2)).unwrap();
        assert_eq!(doubled, items.iter().map(|x| x * 2).collect::<Vec<_>>());
        let err = map_pieces(&items, |&x| {
            if x == 37 {
                Err(format!("item {x}"))
            } else {
                Ok(x)
            }
        });
        assert_eq!(err.unwrap_err(), "item 37");
        assert!(
            map_pieces(&[] as &[u32], |&x| Ok::<_, ()>(x))
                .unwrap()
                .is_empty()
        );
    }
}
