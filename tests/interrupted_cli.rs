//! Commands that write a dataset, ended at moments spread over their run by SIGKILL (nothing
//! can be done about it) or SIGTERM (it can be cleaned up after): afterwards the dataset is the
//! old one or the new one, byte for byte; SIGTERM leaves nothing of ours behind, and what
//! SIGKILL left is gone after the next command. (`annot apply` has its own such test, with the
//! audit log, in `annot_cli`.)

use crate::common::{stderr, tipiano};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Signal {
    Kill,
    Term,
}

/// Runs `args`, ending it with `signal` after `delay` unless it ended by itself: whether the
/// signal ended it, and the process id.
fn interrupt(args: &[&str], signal: Signal, delay: Duration) -> (bool, u32) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tipiano"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait out the delay, or less where the command ends first; an ended (reaped) child is not
    // signalled, since its process id may already be another process's.
    let started = Instant::now();
    let mut ended = child.try_wait().unwrap();
    while started.elapsed() < delay && ended.is_none() {
        std::thread::sleep(Duration::from_millis(5));
        ended = child.try_wait().unwrap();
    }
    let pid = child.id();
    if let Some(status) = ended {
        assert!(status.success(), "{args:?} failed by itself");
        return (false, pid);
    }
    match signal {
        Signal::Kill => {
            let _ = child.kill();
        }
        Signal::Term => {
            let _ = Command::new("kill")
                .args(["-s", "TERM", &child.id().to_string()])
                .status();
        }
    }
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    let expected = match signal {
        Signal::Kill => 9,
        Signal::Term => 15,
    };
    if let Some(code) = status.code() {
        assert_eq!(code, 0, "{args:?} failed by itself");
    }
    (status.signal() == Some(expected), pid)
}

/// Names in `dir` (recursively) of the kinds Tipiano makes while writing — hidden temporary
/// files `.name.….tmp`, staging and commit folders `.tipiano-…` (the lock file stays by
/// design) — made by the process `pid` (their names carry it), or by any with `None`.
fn leftovers_of(dir: &Path, pid: Option<u32>) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return found;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let ours = name.starts_with('.')
            && (name.ends_with(".tmp") || name.starts_with(".tipiano-"))
            && name != ".tipiano.lock";
        let by = pid
            .is_none_or(|p| name.contains(&format!(".{p}-")) || name.contains(&format!("-{p}-")));
        if ours && by {
            found.push(entry.path());
        } else if entry.path().is_dir() {
            found.extend(leftovers_of(&entry.path(), pid));
        }
    }
    found
}

/// Every such name in `dir`, whoever made it.
fn leftovers(dir: &Path) -> Vec<PathBuf> {
    leftovers_of(dir, None)
}

/// Files of `paths`, each read (`None` where absent).
fn snapshot(paths: &[PathBuf]) -> Vec<Option<Vec<u8>>> {
    paths.iter().map(|p| std::fs::read(p).ok()).collect()
}

/// How long `args` takes here, run through to the end.
fn duration(args: &[&str]) -> Duration {
    let started = Instant::now();
    let out = tipiano(args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    started.elapsed()
}

/// A command to interrupt, and what its dataset must look like afterwards.
struct Scenario<'a> {
    args: &'a [&'a str],
    /// How long it takes undisturbed.
    run: Duration,
    /// Puts the old state back.
    reset: &'a dyn Fn(),
    /// Runs after each interruption (a reading command, or nothing).
    settle: &'a dyn Fn(),
    /// The files that must be all old or all new.
    files: &'a [PathBuf],
    old: &'a [Option<Vec<u8>>],
    new: &'a [Option<Vec<u8>>],
    /// Where a SIGTERM may leave nothing of ours.
    watched: &'a Path,
}

impl Scenario<'_> {
    /// Interrupts the command at 14 moments spread over 2 × `run` (the last two at 4 ×), half by
    /// SIGKILL, half by SIGTERM; after each the files are the old or the new ones (both seen,
    /// or the moments missed the run). How many interruptions ended the command, by signal.
    fn interrupt_at_moments_through_the_run(&self) -> [usize; 2] {
        let mut ended = [0; 2];
        let mut saw = [0; 2];
        for attempt in 0..14u32 {
            (self.reset)();
            let signal = if attempt % 2 == 0 {
                Signal::Kill
            } else {
                Signal::Term
            };
            // From the start to twice an undisturbed run, and the last pair at four times it
            // (tests run side by side: a loaded machine stretches the run).
            let step = f64::from(attempt / 2);
            let factor = if step < 6.0 {
                2.0 * step / 6.0 + 0.01
            } else {
                4.0
            };
            let delay = self.run.mul_f64(factor);
            let (signalled, pid) = interrupt(self.args, signal, delay);
            if signalled {
                ended[usize::from(signal == Signal::Term)] += 1;
            }
            if signal == Signal::Term {
                let left = leftovers_of(self.watched, Some(pid));
                assert!(
                    left.is_empty(),
                    "{:?}, SIGTERM after {delay:?}: {left:?}",
                    self.args
                );
            }
            (self.settle)();
            let now = snapshot(self.files);
            if now == self.old {
                saw[0] += 1;
            } else {
                assert!(
                    now == self.new,
                    "{:?}, {signal:?} after {delay:?}: neither the old nor the new {:?}",
                    self.args,
                    self.files
                );
                saw[1] += 1;
            }
        }
        assert!(
            saw[0] > 0 && saw[1] > 0,
            "{:?}: old / new seen {saw:?}",
            self.args
        );
        ended
    }
}

fn generate(out: &Path) -> Vec<String> {
    [
        "corpus",
        "generate",
        "--out",
        out.to_str().unwrap(),
        "--pieces",
        "3",
        "--seed",
        "3",
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn an_interrupted_corpus_generate_leaves_no_corpus_or_the_whole_one() {
    let dir = tempfile::tempdir().unwrap();
    let parent = dir.path().join("corpora");
    let out = parent.join("c");
    let args = generate(&out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = duration(&args);
    let files: Vec<PathBuf> = ["notes.parquet", "metadata.csv", "motion/sim-003.parquet"]
        .iter()
        .map(|f| out.join(f))
        .collect();
    let new = snapshot(&files);
    assert!(new.iter().all(Option::is_some), "{files:?}");
    let old = vec![None; files.len()];
    let reset = || {
        let _ = std::fs::remove_dir_all(&out);
    };
    let ended = Scenario {
        args: &args,
        run,
        reset: &reset,
        settle: &|| {},
        files: &files,
        old: &old,
        new: &new,
        watched: &parent,
    }
    .interrupt_at_moments_through_the_run();
    assert!(
        ended[0] > 0 && ended[1] > 0,
        "ended by KILL / TERM: {ended:?}"
    );
    // The next run in the same folder sweeps what a SIGKILL left.
    reset();
    assert!(tipiano(&args).status.success());
    assert_eq!(leftovers(&parent), Vec::<PathBuf>::new());
}

/// A generated corpus with a split, for the commands that change one.
fn corpus(dir: &Path) -> PathBuf {
    let root = dir.join("c");
    let args = generate(&root);
    let out = tipiano(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", stderr(&out));
    let out = tipiano(&[
        "split",
        "--dataset",
        root.to_str().unwrap(),
        "--ratios",
        "1/1/1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    root
}

#[test]
fn an_interrupted_annot_extract_leaves_the_old_or_the_new_fingering() {
    let dir = tempfile::tempdir().unwrap();
    let root = corpus(dir.path());
    let r = root.to_str().unwrap();
    let args = ["annot", "extract", "--dataset", r];
    let files = vec![root.join("fingering.parquet")];
    let reset = || {
        let _ = std::fs::remove_file(&files[0]);
    };
    reset();
    let run = duration(&args);
    let new = snapshot(&files);
    assert!(new[0].is_some());
    Scenario {
        args: &args,
        run,
        reset: &reset,
        settle: &|| {},
        files: &files,
        old: &[None],
        new: &new,
        watched: &root,
    }
    .interrupt_at_moments_through_the_run();
    assert!(tipiano(&args).status.success());
    assert_eq!(leftovers(&root), Vec::<PathBuf>::new());
}

#[test]
fn an_interrupted_prior_build_leaves_the_old_or_the_new_pair() {
    let dir = tempfile::tempdir().unwrap();
    let root = corpus(dir.path());
    let r = root.to_str().unwrap();
    let files = vec![root.join("prior.parquet"), root.join("prior.json")];
    // The old pair: from another split (other training pieces, another table).
    let split = |ratios: &str| {
        let out = tipiano(&["split", "--dataset", r, "--ratios", ratios, "--force"]);
        assert!(out.status.success(), "{}", stderr(&out));
    };
    let args = ["prior", "build", "--dataset", r];
    split("2/1/0");
    duration(&args);
    let old = snapshot(&files);
    split("1/1/1");
    let run = duration(&args);
    let new = snapshot(&files);
    assert!(old != new && new.iter().all(Option::is_some));
    let reset = || {
        for (path, bytes) in files.iter().zip(&old) {
            std::fs::write(path, bytes.as_ref().unwrap()).unwrap();
        }
    };
    // `prior show` reads the pair, finishing a build stopped after its commit.
    let settle = || {
        let out = tipiano(&["prior", "show", "--dataset", r]);
        assert!(out.status.success(), "{}", stderr(&out));
    };
    Scenario {
        args: &args,
        run,
        reset: &reset,
        settle: &settle,
        files: &files,
        old: &old,
        new: &new,
        watched: &root,
    }
    .interrupt_at_moments_through_the_run();
    assert!(tipiano(&args).status.success());
    assert_eq!(leftovers(&root), Vec::<PathBuf>::new());
}
