//! How Tipiano writes so that nothing a user owns is lost: one protocol, in these modules.
//!
//! 1. **Claim the output first** ([`output`]): before any work, a command claims every path a
//!    user named as its output. A dataset's own files are never an output; an existing output
//!    is replaced only when the user asked for it; a second command asked for the same output
//!    meanwhile is refused at once, naming the first (an OS lock on a hidden file beside it).
//! 2. **Write beside, then rename** ([`atomic`]): a file is written to a temporary file in its
//!    own folder, flushed and fsynced, renamed over its destination, and the folder fsynced.
//!    Whoever kills the process at any instant finds the old file or the new one, never half.
//! 3. **Build folders in staging** ([`staging`]): a dataset, or a folder of motion, is built in
//!    a hidden folder beside its destination and renamed into place only once complete.
//! 4. **Replace files that belong together at one moment** ([`paired`]): `prior.parquet` and
//!    `prior.json` are committed by one folder rename, and whoever reads or writes them next
//!    finishes a commit a killed process left half-way.
//! 5. **One writer of annotators' tables at a time** ([`lock`]): `annot`'s read–change–write
//!    of `fingering.parquet`, `boundaries.parquet` and `audit.jsonl` holds a write lock, and
//!    readers of several of them hold a shared lock that a writer takes only to commit.
//! 6. **Leave nothing behind** ([`signals`], `leftovers`): the temporary names of steps 2–4
//!    are registered while they exist and removed by Ctrl-C or SIGTERM before the process
//!    ends; what SIGKILL leaves, each name saying which process made it, is swept by the next
//!    run writing in the same folder, never a name of a process still running.
//!
//! Every writer of a table goes through these; none writes a user's file in place.

pub mod atomic;
pub(crate) mod leftovers;
pub mod lock;
pub mod output;
pub mod paired;
pub mod signals;
pub mod staging;
