//! `tipiano annot serve`: the review queue as a local web app, one key per decision.
//!
//! The queue is [`queue::select`]'s, ranked as `annot queue` ranks it; each decision is
//! recorded when its key is pressed, through the same crash-safe step as `annot apply`
//! ([`apply::decide`]: the dataset's lock, an audit line, the table replaced atomically, a
//! commit line), so that killing the server loses at most the keypress in flight. The page
//! reads the log again to show progress, so a second reviewer in another browser sees the
//! first's decisions.
//!
//! Security: the server binds 127.0.0.1 unless told otherwise; every request must name the
//! server itself as its `Host` (a page of another site that rebinds its name to 127.0.0.1 is
//! refused), and every request that changes data must carry the random token the page got when
//! it loaded and an `Origin` of the server itself, so that another web page open in the same
//! browser cannot post decisions. Requests name notes by their place in the queue, never by a
//! path: nothing from a request reaches the file system.

use crate::apply::{self, ApplyOptions, Decided, Recorded};
use crate::audit::{self, Verdict};
use crate::picture;
use crate::queue::{self, QueueOptions, QueuedNote};
use crate::review_file::{clock, confidence, short};
use crate::status;
use data_schema::PieceId;
use data_schema::dataset::{Dataset, MotionSource};
use data_schema::durable::lock::{ReadLock, WriteLock};
use data_schema::keyboard::Keyboard;
use data_schema::tables::fingering::Choice;
use data_schema::tables::motion::Motion;
use data_schema::{DataError, Finger, FingeringCode, Hand, Joint, Timestamp};
use serde_json::{Value, json};
use std::io::Read;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};

/// The app's page; its script and style are inline.
const APP: &str = include_str!("serve/app.html");

/// Decisions `z` can take back.
pub const UNDO_DEPTH: usize = 10;

/// The largest request body read, bytes (a decision with its comment is well under 1 KB).
const MAX_BODY: usize = 64 * 1024;

/// How long a decision waits for the dataset's lock before saying who holds it.
const LOCK_WAIT: std::time::Duration = std::time::Duration::from_secs(3);

/// The log's name for the app's decisions (a review file's are named by its path).
const SOURCE: &str = "annot serve";

/// What the app serves.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// Who reviews.
    pub reviewer: String,
    /// Which notes, as `annot queue` chooses them (`views` is not used).
    pub queue: QueueOptions,
    /// Where to listen.
    pub listen: SocketAddr,
}

/// A note of the queue and what the app needs of it.
struct Item {
    queued: QueuedNote,
    /// The note's hand in `notes.parquet`, else the proposal's: the hand `1`–`5` give a
    /// finger of.
    hand: Hand,
}

/// The running app.
pub struct Server {
    http: tiny_http::Server,
    dataset: Dataset,
    options: ServeOptions,
    items: Vec<Item>,
    token: String,
    /// The address the page is served from, as the `Host` and `Origin` it must carry.
    hosts: Vec<String>,
    /// This server's decisions `z` can take back, the latest last; held while a decision is
    /// written, so that the app's writes are one at a time.
    undo: Mutex<Vec<Recorded>>,
    /// The piece whose captured fingertips and wrist were read last (pictures, framing).
    motion: Mutex<Option<(PieceId, Motion)>>,
}

/// Threads answering requests: a page of a long piece being built (a quarter of a second for
/// 14 MB) does not hold up a decision behind it.
const WORKERS: usize = 4;

impl Server {
    /// Chooses the queue (marking its notes `queued`, under the dataset's lock, as `annot
    /// queue` does) and binds `options.listen`.
    pub fn bind(dataset: Dataset, options: ServeOptions) -> Result<Server, DataError> {
        let pass = options.queue.pass;
        let queue = {
            let lock = WriteLock::acquire(&dataset, "tipiano annot serve")?;
            let log = audit::recover(&dataset, &lock)?;
            // The notes decided in the pass come first, in the order first decided (this
            // reviewer's, so that the app shows them done after a restart; another's, for a
            // second opinion), then the queue as ranked.
            let standing = audit::standing(&log.decisions);
            let stands = |d: &audit::Decision| {
                standing
                    .get(&(d.piece_id.clone(), d.note_id, d.pass))
                    .is_some_and(|words| words.iter().any(|w| std::ptr::eq(*w, d)))
            };
            let mut seen = std::collections::HashSet::new();
            let first: Vec<(PieceId, u32)> = log
                .decisions
                .iter()
                .filter(|d| d.pass == pass && stands(d))
                .map(|d| (d.piece_id.clone(), d.note_id))
                .filter(|note| seen.insert(note.clone()))
                .collect();
            let queue = queue::select(&dataset, &options.queue, &log.decided_in(pass), &first)?;
            queue::mark_queued(&dataset, &queue)?;
            queue
        };
        let items = queue
            .notes
            .into_iter()
            .map(|q| {
                let hand = q
                    .note
                    .hand
                    .or(q.fingering.code.hand())
                    .unwrap_or(Hand::Right);
                Item { queued: q, hand }
            })
            .collect();
        let http = tiny_http::Server::http(options.listen).map_err(|e| {
            DataError::invalid(
                dataset.root(),
                format!("cannot listen on {}: {e}", options.listen),
            )
        })?;
        let port = http
            .server_addr()
            .to_ip()
            .map(|a| a.port())
            .unwrap_or(options.listen.port());
        let mut hosts = vec![format!("127.0.0.1:{port}"), format!("localhost:{port}")];
        if !options.listen.ip().is_loopback() {
            hosts.push(SocketAddr::new(options.listen.ip(), port).to_string());
        }
        Ok(Server {
            http,
            dataset,
            options,
            items,
            token: random_token()?,
            hosts,
            undo: Mutex::new(Vec::new()),
            motion: Mutex::new(None),
        })
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.hosts[0])
    }

    /// Notes in the queue.
    pub fn queued(&self) -> usize {
        self.items.len()
    }

    /// Serves until the process ends.
    pub fn run(self) -> Result<(), DataError> {
        let server = Arc::new(self);
        let (stopped, why) = std::sync::mpsc::channel();
        for _ in 0..WORKERS {
            let server = Arc::clone(&server);
            let stopped = stopped.clone();
            std::thread::spawn(move || {
                loop {
                    match server.http.recv() {
                        Ok(request) => server.answer(request),
                        Err(e) => {
                            let _ = stopped.send(e.to_string());
                            return;
                        }
                    }
                }
            });
        }
        let why = why.recv().unwrap_or_else(|_| "every worker ended".into());
        Err(DataError::invalid(
            server.dataset.root(),
            format!("the server stopped: {why}"),
        ))
    }

    fn answer(&self, mut request: tiny_http::Request) {
        let header = |name: &'static str| {
            request
                .headers()
                .iter()
                .find(|h| h.field.equiv(name))
                .map(|h| h.value.as_str().to_string())
        };
        let host = header("Host");
        let origin = header("Origin");
        let token = header("X-Tipiano-Token");
        let url = request.url().to_string();
        let post = *request.method() == tiny_http::Method::Post;
        let get = *request.method() == tiny_http::Method::Get;
        let reply = if host.is_none_or(|h| !self.hosts.contains(&h)) {
            Reply::refused("this server answers to its own address only")
        } else if !(get || post) {
            Reply::message(405, "GET or POST only")
        } else if post && !self.same_origin(origin.as_deref()) {
            Reply::refused("a change must come from the app's own page (Origin)")
        } else if post && token.as_deref() != Some(self.token.as_str()) {
            Reply::refused("a change must carry the app's token: reload the page")
        } else if post {
            let mut body = Vec::new();
            let read = request
                .as_reader()
                .take(MAX_BODY as u64 + 1)
                .read_to_end(&mut body);
            match read {
                Ok(n) if n <= MAX_BODY => self.post(&url, &body),
                Ok(_) => Reply::bad("the request is too large"),
                Err(e) => Reply::bad(&format!("the request could not be read: {e}")),
            }
        } else {
            self.get(&url)
        };
        let response = tiny_http::Response::from_data(reply.body)
            .with_status_code(reply.status)
            .with_header(header_line("Content-Type", reply.content_type))
            .with_header(header_line("Cache-Control", "no-store"))
            .with_header(header_line("X-Content-Type-Options", "nosniff"))
            .with_header(header_line("X-Frame-Options", "SAMEORIGIN"));
        // A browser gone away mid-answer is its own business.
        let _ = request.respond(response);
    }

    fn same_origin(&self, origin: Option<&str>) -> bool {
        origin.is_some_and(|o| {
            o.strip_prefix("http://")
                .is_some_and(|h| self.hosts.iter().any(|x| x == h))
        })
    }

    fn get(&self, url: &str) -> Reply {
        let path = url.split(['?', '#']).next().unwrap_or("");
        let index = |prefix: &str| {
            path.strip_prefix(prefix)
                .and_then(|i| i.parse::<usize>().ok())
                .filter(|&i| i < self.items.len())
        };
        let result = if path == "/" {
            Ok(Reply::html(self.page()))
        } else if path == "/api/queue" {
            self.queue_json().map(Reply::json)
        } else if let Some(i) = index("/api/note/") {
            self.note_json(i).map(Reply::json)
        } else if let Some(i) = index("/picture/") {
            self.picture(i).map(|svg| Reply {
                status: 200,
                content_type: "image/svg+xml",
                body: svg.into_bytes(),
            })
        } else if let Some(i) = index("/view/") {
            self.view(i).map(Reply::html)
        } else if path == "/status" {
            self.status_page().map(Reply::html)
        } else {
            return Reply::not_found();
        };
        result.unwrap_or_else(|e| Reply::error(&e.to_string()))
    }

    fn post(&self, url: &str, body: &[u8]) -> Reply {
        let request: Value = match serde_json::from_slice(body) {
            Ok(v) => v,
            Err(e) => return Reply::bad(&format!("not JSON: {e}")),
        };
        let result = match url {
            "/api/decide" => self.decide(&request),
            "/api/undo" => self.undo(),
            _ => return Reply::not_found(),
        };
        match result {
            Ok(v) => Reply::json(v),
            Err(Failure::Bad(m)) => Reply::bad(&m),
            Err(Failure::Data(m)) => Reply::error(&m),
        }
    }

    fn page(&self) -> String {
        let config = json!({
            "token": self.token,
            "reviewer": self.options.reviewer,
            "pass": self.options.queue.pass.as_str(),
            "dataset": self.dataset.root().display().to_string(),
            "undo_depth": UNDO_DEPTH,
        });
        APP.replace("{{CONFIG}}", &config.to_string().replace('<', "\\u003c"))
    }

    /// The queue with each note's standing words, read from the log as it stands.
    fn queue_json(&self) -> Result<Value, DataError> {
        let log = audit::committed(&self.dataset, &ReadLock::acquire(&self.dataset)?)?;
        let standing = audit::standing(&log.decisions);
        let mut counts = [0usize; 3];
        let notes: Vec<Value> = self
            .items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                let q = &item.queued;
                let key = (
                    q.note.piece_id.clone(),
                    q.note.note_id,
                    self.options.queue.pass,
                );
                let words = standing.get(&key).map(Vec::as_slice).unwrap_or_default();
                let word = |d: &audit::Decision| match d.verdict() {
                    Some(Verdict::Finger(code)) => short(code),
                    _ => "?".to_string(),
                };
                let mine = words.iter().find(|d| d.reviewer == self.options.reviewer);
                let state = match mine.and_then(|d| d.verdict()) {
                    Some(Verdict::Finger(_)) => "done",
                    Some(Verdict::Unsure) => "unsure",
                    None => "left",
                };
                counts[match state {
                    "done" => 0,
                    "unsure" => 1,
                    _ => 2,
                }] += 1;
                let others: Vec<Value> = words
                    .iter()
                    .filter(|d| d.reviewer != self.options.reviewer)
                    .map(|d| json!({"reviewer": d.reviewer, "said": word(d)}))
                    .collect();
                json!({
                    "index": i,
                    "piece": q.note.piece_id.as_str(),
                    "note": q.note.note_id,
                    "onset_s": q.note.onset_s,
                    "time": clock(q.note.onset_s),
                    "pitch": q.note.key.name(),
                    "hand": item.hand.letter(),
                    "proposed": short(q.fingering.code),
                    "runner_up": q.fingering.runner_up.map(short),
                    "confidence": confidence(q.fingering.confidence),
                    "reason": q.fingering.reason,
                    "state": state,
                    "mine": mine.map(|d| word(d)),
                    "outcome": mine.map(|d| d.outcome),
                    "comment": mine.and_then(|d| d.comment.clone()),
                    "others": others,
                })
            })
            .collect();
        Ok(json!({
            "notes": notes,
            "progress": {"done": counts[0], "unsure": counts[1], "left": counts[2]},
            "undo": self.undo.lock().unwrap_or_else(|p| p.into_inner()).len(),
        }))
    }

    /// One note in full: the surrounding notes with their fingers, and where its hand is.
    fn note_json(&self, i: usize) -> Result<Value, DataError> {
        let (piece, onset_s, hand) = {
            let item = &self.items[i];
            (
                item.queued.note.piece_id.clone(),
                item.queued.note.onset_s,
                item.hand,
            )
        };
        let frame = self.frame_at(onset_s);
        let look = self.with_motion(&piece, |motion| {
            let mut joints = vec![Joint::WRIST];
            joints.extend(Finger::ALL.map(Joint::tip));
            let seen: Vec<glam::Vec3> = joints
                .into_iter()
                .filter_map(|j| motion.position(hand, frame, j))
                .collect();
            (!seen.is_empty()).then(|| seen.iter().copied().sum::<glam::Vec3>() / seen.len() as f32)
        })?;
        let q = &self.items[i].queued;
        let mut strip: Vec<Value> = q
            .around
            .iter()
            .map(|(n, code)| json!({"dt": n.onset_s - onset_s, "pitch": n.key.name(), "finger": short(*code), "key": n.key.index()}))
            .collect();
        strip.push(json!({"dt": 0.0, "pitch": q.note.key.name(), "finger": short(q.fingering.code), "key": q.note.key.index(), "this": true}));
        strip.sort_by(|a, b| {
            a["dt"]
                .as_f64()
                .unwrap_or(0.0)
                .total_cmp(&b["dt"].as_f64().unwrap_or(0.0))
        });
        Ok(json!({
            "index": i,
            "frame": frame,
            "look": look.map(|v| [v.x, v.y, v.z]),
            "proposed_code": q.fingering.code.get(),
            "runner_up_code": q.fingering.runner_up.map(FingeringCode::get),
            "prev": q.neighbours[0].map(short),
            "next": q.neighbours[1].map(short),
            "strip": strip,
        }))
    }

    /// The frame of a note's onset.
    fn frame_at(&self, onset_s: f64) -> usize {
        self.dataset.info().fps.frame_at_or_after(onset_s) as usize
    }

    /// `f` of the captured wrists and fingertips of `piece`, read once while the reviewer stays
    /// in it.
    fn with_motion<T>(
        &self,
        piece: &PieceId,
        f: impl FnOnce(&Motion) -> T,
    ) -> Result<T, DataError> {
        let mut cached = self.motion.lock().unwrap_or_else(|p| p.into_inner());
        if cached.as_ref().is_none_or(|(p, _)| p != piece) {
            let pieces = self.dataset.pieces(None)?;
            let meta = pieces
                .iter()
                .find(|m| &m.piece_id == piece)
                .ok_or_else(|| {
                    DataError::invalid(
                        self.dataset.metadata_path(),
                        format!("piece {piece} is not in metadata.csv"),
                    )
                })?;
            let mut joints = vec![Joint::WRIST];
            joints.extend(Joint::fingertips());
            let motion = self
                .dataset
                .read_motion(&MotionSource::Captured, meta, &joints)?;
            *cached = Some((piece.clone(), motion));
        }
        Ok(f(&cached.as_ref().expect("just read").1))
    }

    fn picture(&self, i: usize) -> Result<String, DataError> {
        let q = &self.items[i].queued;
        let frame = self.frame_at(q.note.onset_s);
        self.with_motion(&q.note.piece_id, |motion| {
            let frame = frame.min(motion.n_frames().saturating_sub(1));
            picture::render(&Keyboard::standard(), motion, frame, q)
        })
    }

    /// The viewer page of the note's piece (`tipiano view` of its captured motion), sent per
    /// piece as the reviewer reaches it.
    fn view(&self, i: usize) -> Result<String, DataError> {
        let piece = &self.items[i].queued.note.piece_id;
        let pages = scene::view::Pages::read(&self.dataset, Choice::Best)?;
        pages.html(piece, &[MotionSource::Captured], self.dataset.root())
    }

    fn status_page(&self) -> Result<String, DataError> {
        let s = status::of_dataset(&self.dataset, &ReadLock::acquire(&self.dataset)?)?;
        Ok(status::html(&s))
    }

    fn decide(&self, request: &Value) -> Result<Value, Failure> {
        let started = std::time::Instant::now();
        let i = request["index"]
            .as_u64()
            .map(|i| i as usize)
            .filter(|&i| i < self.items.len())
            .ok_or_else(|| Failure::Bad("`index`: not a note of the queue".into()))?;
        let item = &self.items[i];
        let proposed = item.queued.fingering.code;
        let verdict = match request["verdict"].as_str() {
            Some("ok") => Verdict::Finger(proposed),
            Some("?") => Verdict::Unsure,
            Some(other) => {
                let (hand, number) = match other.split_at_checked(1) {
                    Some(("L", n)) => (Hand::Left, n),
                    Some(("R", n)) => (Hand::Right, n),
                    _ => return Err(Failure::Bad(format!("`{other}` is not a decision"))),
                };
                let finger = number
                    .parse::<i64>()
                    .ok()
                    .and_then(Finger::from_number)
                    .ok_or_else(|| Failure::Bad(format!("`{other}` is not a finger")))?;
                Verdict::Finger(FingeringCode::of(hand, finger))
            }
            None => {
                return Err(Failure::Bad(
                    "`verdict`: give `ok`, `?` or a finger like R3".into(),
                ));
            }
        };
        // As `apply` checks a file's rows: a finger (accepted or given) of the note's own hand.
        if let (Verdict::Finger(code), Some(hand)) = (verdict, item.queued.note.hand)
            && code.hand() != Some(hand)
        {
            return Err(Failure::Bad(format!(
                "note {} of piece {} is the {hand} hand's (notes.parquet): give a finger of that hand",
                item.queued.note.note_id, item.queued.note.piece_id
            )));
        }
        let comment = request["comment"]
            .as_str()
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .map(str::to_string);
        let row = Decided {
            piece: item.queued.note.piece_id.clone(),
            note_id: item.queued.note.note_id,
            verdict,
            comment,
        };
        let options = ApplyOptions {
            reviewer: self.options.reviewer.clone(),
            pass: self.options.queue.pass,
            at: Timestamp::now(),
        };
        let mut undo = self.undo.lock().unwrap_or_else(|p| p.into_inner());
        let lock = self.lock()?;
        let recorded =
            apply::decide(&self.dataset, &lock, row, SOURCE, &options).map_err(Failure::data)?;
        drop(lock);
        let outcome = recorded.as_ref().map(|r| r.decision.outcome);
        if let Some(r) = recorded {
            undo.push(r);
            if undo.len() > UNDO_DEPTH {
                undo.remove(0);
            }
        }
        // How long the server took to have it on disk, and when it was (ms since 1970, the
        // clock the page's key times can be read against on the same machine).
        let write_ms = started.elapsed().as_secs_f64() * 1000.0;
        let on_disk_at_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1000.0);
        Ok(json!({
            "index": i,
            "outcome": outcome,
            "repeated": outcome.is_none(),
            "write_ms": write_ms,
            "on_disk_at_ms": on_disk_at_ms,
        }))
    }

    /// The dataset's lock, waited for a moment: another reviewer's server, or an `apply`,
    /// holds it for the few milliseconds of their own write.
    fn lock(&self) -> Result<WriteLock, Failure> {
        let deadline = std::time::Instant::now() + LOCK_WAIT;
        loop {
            match WriteLock::acquire(&self.dataset, "tipiano annot serve") {
                Ok(lock) => return Ok(lock),
                Err(e) if WriteLock::is_read_only_error(&e) => return Err(Failure::data(e)),
                Err(e) if std::time::Instant::now() >= deadline => return Err(Failure::data(e)),
                Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
            }
        }
    }

    fn undo(&self) -> Result<Value, Failure> {
        let mut undo = self.undo.lock().unwrap_or_else(|p| p.into_inner());
        let Some(last) = undo.last() else {
            return Err(Failure::Bad("nothing to undo".into()));
        };
        let lock = self.lock()?;
        apply::undo(
            &self.dataset,
            &lock,
            &last.decision,
            &last.before,
            SOURCE,
            &Timestamp::now(),
        )
        .map_err(Failure::data)?;
        let undone = undo.pop().expect("checked");
        let index = self.items.iter().position(|it| {
            it.queued.note.piece_id == undone.decision.piece_id
                && it.queued.note.note_id == undone.decision.note_id
        });
        Ok(json!({"index": index, "undone": undone.decision.outcome}))
    }
}

/// Why a change was not made: the request's fault (400), or the dataset's (500, said whole).
enum Failure {
    Bad(String),
    Data(String),
}

impl Failure {
    fn data(e: impl std::fmt::Display) -> Failure {
        Failure::Data(e.to_string())
    }
}

struct Reply {
    status: u16,
    content_type: &'static str,
    body: Vec<u8>,
}

impl Reply {
    fn html(text: String) -> Reply {
        Reply {
            status: 200,
            content_type: "text/html; charset=utf-8",
            body: text.into_bytes(),
        }
    }
    fn json(value: Value) -> Reply {
        Reply {
            status: 200,
            content_type: "application/json",
            body: value.to_string().into_bytes(),
        }
    }
    fn message(status: u16, text: &str) -> Reply {
        Reply {
            status,
            content_type: "application/json",
            body: json!({ "error": text }).to_string().into_bytes(),
        }
    }
    fn refused(why: &str) -> Reply {
        Reply::message(403, why)
    }
    fn bad(why: &str) -> Reply {
        Reply::message(400, why)
    }
    fn not_found() -> Reply {
        Reply::message(404, "no such page")
    }
    fn error(why: &str) -> Reply {
        Reply::message(500, why)
    }
}

fn header_line(name: &str, value: &str) -> tiny_http::Header {
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("a plain header")
}

/// 128 random bits from the operating system, hex.
fn random_token() -> Result<String, DataError> {
    let path = std::path::Path::new("/dev/urandom");
    let mut bytes = [0u8; 16];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| DataError::file(path, e))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}
