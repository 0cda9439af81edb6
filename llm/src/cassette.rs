//! Record/replay of LLM calls in a readable JSON-lines file.
//!
//! Line 1 is a header (`{"cassette":"safegpt","format":1,"templates":{...}}`); every later line
//! is one interaction: its key (SHA-256 of the canonical request), its occurrence number for
//! that key (`seq`), the run and call index that produced it, the canonical request (for
//! review and for the nearest-miss report) and the reply. Requests are an allow-list of
//! fields, so headers and API keys can never be recorded.
//!
//! Modes: `replay` (strict: a miss is an error naming the request and the nearest recorded
//! one; with a stand-in, [`CassetteBackend::with_stand_in`], the stand-in answers it instead,
//! see [`crate::miss`]), `record` (call the inner backend and store everything, replacing the file), `auto`
//! (replay what is there, record the rest) and `live` (no cassette at all; see
//! [`CassetteBackend::open`]). New interactions are appended and flushed one line at a time,
//! so an interrupted recording keeps everything recorded so far; [`Backend::finish`] then
//! rewrites the file in a stable order (by run, then call index) through a temporary file.
//!
//! Several calls can come at once ([`Backend::complete_many`]): hits are answered locally,
//! the misses go to the live backend together, and they are numbered and recorded in the
//! order of the calls, never in the order the replies arrived. A recording made with the live
//! backend's concurrency above 1 says so in its header (`"concurrency"`), and a replay then
//! reports the same concurrency, so the planner groups the same decisions and asks for the
//! same prompts as when it was recorded.

use super::backend::{Backend, Call, Completion, LlmError};
use super::client::MAX_CONCURRENCY;
use super::request::ChatRequest;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// How the cassette is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordMode {
    /// Only recorded interactions; a miss is an error. Never touches the network.
    Replay,
    /// Call the backend for everything and record it (replaces the file).
    Record,
    /// Replay what is recorded, call and record the rest.
    Auto,
    /// No cassette: call the backend directly.
    Live,
}

impl RecordMode {
    /// Every mode, in the order the command line lists them.
    pub const ALL: [RecordMode; 4] = [
        RecordMode::Replay,
        RecordMode::Record,
        RecordMode::Auto,
        RecordMode::Live,
    ];

    /// The mode's name in `safegpt.toml` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            RecordMode::Replay => "replay",
            RecordMode::Record => "record",
            RecordMode::Auto => "auto",
            RecordMode::Live => "live",
        }
    }
}

/// One recorded call.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interaction {
    /// SHA-256 of the canonical request.
    pub key: String,
    /// How many earlier interactions of the same run share the key.
    pub seq: u32,
    /// Which run recorded it (`scenario/seed/policy`).
    pub run: String,
    /// The call's index within its run.
    pub n: u64,
    /// The canonical request.
    pub request: ChatRequest,
    /// The reply.
    pub response: Completion,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Header {
    cassette: String,
    format: u32,
    templates: BTreeMap<String, String>,
    /// The live backend's concurrency when it was recorded, if above 1 (absent: 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    concurrency: Option<usize>,
}

/// A cassette in front of an optional live backend.
pub struct CassetteBackend {
    path: PathBuf,
    mode: RecordMode,
    inner: Option<Box<dyn Backend>>,
    recorded: BTreeMap<(String, u32), Interaction>,
    header: Header,
    seen: BTreeMap<String, u32>,
    run: String,
    calls: u64,
    appender: Option<File>,
    fresh: Vec<Interaction>,
    /// Interactions recorded by this backend since it was opened (`fresh` is emptied by
    /// `finish`, this count is not, so the report's `recorded_now` survives the episode's end).
    recorded_count: u64,
    recorded_templates: Option<BTreeMap<String, String>>,
    recorded_concurrency: Option<usize>,
    /// Bytes of the file that hold whole, valid lines (what `auto` appends after).
    valid_len: u64,
    /// What answers a miss in `replay` mode instead of the miss error, if anything.
    stand_in: Option<Box<dyn Backend>>,
    /// Misses the stand-in answered.
    stand_in_answers: u64,
}

/// What the cassette made of one call.
enum Lookup {
    /// Answered from the cassette: a recorded reply, or a miss error in strict replay.
    Answered(Result<Completion, LlmError>),
    /// For the live backend to answer, then to be recorded.
    Miss(Miss),
}

/// A call the cassette could not answer, waiting for the live backend.
struct Miss {
    index: usize,
    key: String,
    seq: u32,
    n: u64,
    request: ChatRequest,
}

/// The first 12 characters of a key, for messages (a key read from a file may be shorter).
fn short(key: &str) -> &str {
    key.char_indices().nth(12).map_or(key, |(i, _)| &key[..i])
}

fn cassette_error(path: &Path, detail: impl Into<String>) -> LlmError {
    LlmError::Cassette {
        path: path.display().to_string(),
        detail: detail.into(),
    }
}

impl CassetteBackend {
    /// Opens `path` in `mode` for run `run`. `inner` is the live backend for `record` and
    /// `auto` (required there). `templates` are the current prompt hashes, kept in the header
    /// to explain misses caused by edited prompts.
    pub fn open(
        path: &Path,
        mode: RecordMode,
        inner: Option<Box<dyn Backend>>,
        run: &str,
        templates: BTreeMap<String, String>,
    ) -> Result<CassetteBackend, LlmError> {
        let live_concurrency = inner.as_ref().map_or(1, |b| b.concurrency());
        let header = Header {
            cassette: "safegpt".into(),
            format: 1,
            templates,
            concurrency: (live_concurrency > 1).then_some(live_concurrency),
        };
        let mut c = CassetteBackend {
            path: path.to_path_buf(),
            mode,
            inner,
            recorded: BTreeMap::new(),
            header,
            seen: BTreeMap::new(),
            run: run.to_string(),
            calls: 0,
            appender: None,
            fresh: Vec::new(),
            recorded_count: 0,
            recorded_templates: None,
            recorded_concurrency: None,
            valid_len: 0,
            stand_in: None,
            stand_in_answers: 0,
        };
        if matches!(mode, RecordMode::Record | RecordMode::Auto) && c.inner.is_none() {
            return Err(cassette_error(path, "recording needs a live backend"));
        }
        match mode {
            RecordMode::Replay | RecordMode::Auto => c.load()?,
            RecordMode::Record | RecordMode::Live => {}
        }
        if mode == RecordMode::Auto && c.recorded_templates.is_some() {
            let recorded = c.recorded_concurrency.unwrap_or(1);
            if (recorded > 1) != (live_concurrency > 1) {
                return Err(LlmError::InvalidSetting {
                    key: "llm.server.concurrency".into(),
                    message: format!(
                        "cassette {} was recorded with concurrency {recorded}, but it is {live_concurrency} now; \
                         same-instant decisions are planned differently at 1 and above 1, so new \
                         recordings would not match the old ones. Use the recorded setting, or \
                         re-record with `--record-mode record`",
                        path.display()
                    ),
                });
            }
        }
        Ok(c)
    }

    fn load(&mut self) -> Result<(), LlmError> {
        let bytes = match std::fs::read(&self.path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && self.mode == RecordMode::Auto => {
                return Ok(());
            }
            Err(e) => return Err(cassette_error(&self.path, format!("cannot open: {e}"))),
        };
        self.read(&bytes)
    }

    /// Reads a cassette's bytes. A last line without its newline that does not parse is the
    /// trace of an interrupted append: it is left out (and cut off before `auto` appends),
    /// so a recording stopped at any point replays everything it holds. Any other bad line
    /// is an error naming it.
    fn read(&mut self, bytes: &[u8]) -> Result<(), LlmError> {
        let mut start = 0;
        let mut i = 0;
        self.valid_len = 0;
        while start < bytes.len() {
            let (end, complete) = match bytes[start..].iter().position(|&b| b == b'\n') {
                Some(p) => (start + p, true),
                None => (bytes.len(), false),
            };
            let raw = &bytes[start..end];
            let next = if complete { end + 1 } else { end };
            let line_no = i + 1;
            let first = i == 0;
            i += 1;
            let parsed = self.read_line(raw, first, line_no);
            match parsed {
                Ok(()) => self.valid_len = next as u64,
                Err(_) if !complete => break,
                Err(e) => return Err(e),
            }
            start = next;
        }
        Ok(())
    }

    fn read_line(&mut self, raw: &[u8], first: bool, line_no: usize) -> Result<(), LlmError> {
        let line = std::str::from_utf8(raw)
            .map_err(|_| cassette_error(&self.path, format!("line {line_no}: not UTF-8 text")))?;
        if line.trim().is_empty() {
            return Ok(());
        }
        if first {
            let h: Header = serde_json::from_str(line).map_err(|e| {
                cassette_error(&self.path, format!("line 1: not a cassette header: {e}"))
            })?;
            self.recorded_templates = Some(h.templates);
            self.recorded_concurrency = h.concurrency;
            return Ok(());
        }
        let it: Interaction = serde_json::from_str(line).map_err(|e| {
            cassette_error(
                &self.path,
                format!("line {line_no}: corrupt interaction ({e}); the other lines are intact, remove or re-record this one"),
            )
        })?;
        self.recorded
            .insert((format!("{}\u{0}{}", it.run, it.key), it.seq), it);
        Ok(())
    }

    /// In `replay` mode, lets `stand_in` answer what the cassette holds no reply for instead
    /// of failing (see [`crate::miss`]): its replies are marked with
    /// [`crate::miss::STAND_IN_FINISH`], counted (`stand_in_answers` in [`Backend::stats`])
    /// and never recorded. Other modes ignore it.
    pub fn with_stand_in(mut self, stand_in: Box<dyn Backend>) -> CassetteBackend {
        self.stand_in = Some(stand_in);
        self
    }

    /// Misses the stand-in answered so far.
    pub fn stand_in_answers(&self) -> u64 {
        self.stand_in_answers
    }

    /// Whether a miss goes to the stand-in rather than failing or being recorded.
    fn stands_in(&self) -> bool {
        self.mode == RecordMode::Replay && self.stand_in.is_some()
    }

    /// The stand-in's answer to a miss, marked and counted.
    fn stand_in_reply(&mut self, reply: Completion) -> Completion {
        self.stand_in_answers += 1;
        Completion {
            finish_reason: crate::miss::STAND_IN_FINISH.to_string(),
            ..reply
        }
    }

    /// A cassette read from memory for strict replay, as [`CassetteBackend::open`] in `replay`
    /// mode reads the file `path` (for the fuzz targets and tests; nothing is written).
    pub fn replay_from_bytes(
        path: &Path,
        bytes: &[u8],
        run: &str,
    ) -> Result<CassetteBackend, LlmError> {
        let mut c = CassetteBackend::open(path, RecordMode::Live, None, run, BTreeMap::new())?;
        c.mode = RecordMode::Replay;
        c.read(bytes)?;
        Ok(c)
    }

    /// Answers `request` from the cassette alone, numbering it as a call of this run: the
    /// recorded reply, or the miss error of strict replay.
    pub fn replay_request(&mut self, request: ChatRequest) -> Result<Completion, LlmError> {
        match self.replay(0, request) {
            Lookup::Answered(answer) => answer,
            Lookup::Miss(miss) => Err(LlmError::CassetteMiss(
                self.miss_report(&miss.request, &miss.key),
            )),
        }
    }

    /// Every interaction read from the file, in (run, key, occurrence) order.
    pub fn recorded(&self) -> impl Iterator<Item = &Interaction> {
        self.recorded.values()
    }

    fn lookup(&self, key: &str, seq: u32) -> Option<&Interaction> {
        self.recorded
            .get(&(format!("{}\u{0}{key}", self.run), seq))
            .or_else(|| {
                // A cassette recorded under another run name still replays when the requests
                // are identical (e.g. the same scenario under a renamed file).
                self.recorded
                    .values()
                    .find(|it| it.key == key && it.seq == seq)
            })
    }

    fn miss_report(&self, request: &ChatRequest, key: &str) -> String {
        let wanted = &request
            .messages
            .last()
            .map(|m| m.content.clone())
            .unwrap_or_default();
        let nearest = self
            .recorded
            .values()
            .filter(|it| it.request.model == request.model)
            .map(|it| {
                let got = it
                    .request
                    .messages
                    .last()
                    .map(|m| m.content.as_str())
                    .unwrap_or("");
                let same = wanted
                    .lines()
                    .zip(got.lines())
                    .take_while(|(a, b)| a == b)
                    .count();
                (same, it)
            })
            .max_by_key(|(same, it)| (*same, std::cmp::Reverse(it.n)));
        let mut msg = format!(
            "cassette {}: no recorded reply for this {} request (model {}, key {}, run {}).",
            self.path.display(),
            if request
                .messages
                .last()
                .is_some_and(|m| m.content.contains("Action Plan"))
            {
                "On-Device"
            } else {
                "Global"
            },
            request.model,
            short(key),
            self.run,
        );
        let models: std::collections::BTreeSet<&str> = self
            .recorded
            .values()
            .map(|it| it.request.model.as_str())
            .collect();
        if nearest.is_none() && !models.is_empty() {
            let held: Vec<String> = models.iter().map(|m| format!("`{m}`")).collect();
            let first = models.iter().next().copied().unwrap_or_default();
            let config = std::path::Path::new("configs").join(format!("{first}.toml"));
            let fix = if config.exists() {
                format!("did you forget `--config {}`?", config.display())
            } else {
                format!("did you forget `--config FILE` with a model named `{first}`?")
            };
            msg.push_str(&format!(
                " This cassette holds model {}, not `{}`: {fix}",
                held.join(", "),
                request.model
            ));
            return msg;
        }
        match nearest {
            None => msg.push_str(" The cassette holds no interaction for this model."),
            Some((same, it)) => {
                let line_no = same + 1;
                let want = wanted.lines().nth(same).unwrap_or("<end of prompt>");
                let got = it
                    .request
                    .messages
                    .last()
                    .and_then(|m| m.content.lines().nth(same))
                    .unwrap_or("<end of prompt>");
                msg.push_str(&format!(
                    "\nNearest recorded: call {} of run {} (key {}); the prompts first differ at line {line_no}:\n  wanted:   {want}\n  recorded: {got}",
                    it.n, it.run, short(&it.key)
                ));
            }
        }
        if self
            .recorded_templates
            .as_ref()
            .is_some_and(|t| *t != self.header.templates)
        {
            msg.push_str("\nThe prompt templates changed since this cassette was recorded.");
        }
        msg.push_str(
            "\nRe-record with `--record-mode record` (or `auto` to add only what is missing).",
        );
        msg
    }

    fn append(&mut self, it: &Interaction) -> Result<(), LlmError> {
        if self.appender.is_none() {
            if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|e| cassette_error(&self.path, e.to_string()))?;
            }
            let fresh_file =
                self.mode == RecordMode::Record || !self.path.exists() || self.valid_len == 0;
            let mut f = OpenOptions::new()
                .create(true)
                .append(true)
                .truncate(false)
                .open(&self.path)
                .map_err(|e| cassette_error(&self.path, format!("cannot open for writing: {e}")))?;
            if !fresh_file {
                // Cut off what an interrupted append left after the last whole line, and end
                // that line if a hand edit removed its newline.
                let len = f.metadata().map(|m| m.len()).unwrap_or(self.valid_len);
                if len > self.valid_len {
                    f.set_len(self.valid_len)
                        .map_err(|e| cassette_error(&self.path, e.to_string()))?;
                }
                let ends_line = std::fs::read(&self.path)
                    .map(|b| b.last().is_none_or(|&c| c == b'\n'))
                    .unwrap_or(true);
                if !ends_line {
                    f.write_all(b"\n")
                        .map_err(|e| cassette_error(&self.path, e.to_string()))?;
                }
            }
            if fresh_file {
                f.set_len(0)
                    .map_err(|e| cassette_error(&self.path, e.to_string()))?;
                let mut line = serde_json::to_string(&self.header).unwrap_or_default();
                line.push('\n');
                f.write_all(line.as_bytes())
                    .map_err(|e| cassette_error(&self.path, e.to_string()))?;
            }
            self.appender = Some(f);
        }
        let mut line = serde_json::to_string(it).unwrap_or_default();
        line.push('\n');
        let f = self.appender.as_mut().expect("opened above");
        // One write per line: an interrupted run leaves whole lines only.
        f.write_all(line.as_bytes())
            .and_then(|_| f.flush())
            .map_err(|e| cassette_error(&self.path, format!("cannot append: {e}")))
    }

    /// Numbers `request` (occurrence of its key, call index) and answers it from the cassette
    /// if it can. `index` is the call's position in its batch.
    fn replay(&mut self, index: usize, request: ChatRequest) -> Lookup {
        let key = request.key();
        let seq = {
            let s = self.seen.entry(key.clone()).or_insert(0);
            *s += 1;
            *s - 1
        };
        let n = self.calls;
        self.calls += 1;
        if self.mode != RecordMode::Record {
            if let Some(it) = self.lookup(&key, seq) {
                return Lookup::Answered(Ok(it.response.clone()));
            }
            if self.mode == RecordMode::Replay && self.stand_in.is_none() {
                return Lookup::Answered(Err(LlmError::CassetteMiss(
                    self.miss_report(&request, &key),
                )));
            }
        }
        Lookup::Miss(Miss {
            index,
            key,
            seq,
            n,
            request,
        })
    }

    /// Stores the live backend's answer to `miss` and returns it.
    fn record(&mut self, miss: Miss, response: Completion) -> Result<Completion, LlmError> {
        let it = Interaction {
            key: miss.key,
            seq: miss.seq,
            run: self.run.clone(),
            n: miss.n,
            request: miss.request,
            response: response.clone(),
        };
        self.append(&it)?;
        self.fresh.push(it);
        self.recorded_count += 1;
        Ok(response)
    }

    /// Starts the same run again from its first call (for replaying one run repeatedly).
    pub fn rewind(&mut self) {
        self.seen.clear();
        self.calls = 0;
    }

    /// Interactions recorded in this session.
    pub fn fresh(&self) -> &[Interaction] {
        &self.fresh
    }
}

impl Backend for CassetteBackend {
    fn describe(&self) -> String {
        // The file name only: reports must not depend on where the repository is checked out.
        let name = self.path.file_name().map_or_else(
            || self.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let stand_in = if self.stands_in() { "+stand_in" } else { "" };
        format!("cassette:{name}:{:?}{stand_in}", self.mode).to_lowercase()
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        let request = call.request()?;
        if self.mode == RecordMode::Live {
            return match &mut self.inner {
                Some(inner) => inner.complete(call),
                None => Err(cassette_error(&self.path, "live mode needs a backend")),
            };
        }
        let miss = match self.replay(0, request) {
            Lookup::Answered(answer) => return answer,
            Lookup::Miss(miss) => miss,
        };
        if self.stands_in() {
            let reply = match self.stand_in.as_mut() {
                Some(stand_in) => stand_in.complete(call)?,
                None => return Err(cassette_error(&self.path, "no stand-in")),
            };
            return Ok(self.stand_in_reply(reply));
        }
        let inner = self
            .inner
            .as_mut()
            .ok_or_else(|| cassette_error(&self.path, "recording needs a live backend"))?;
        let response = inner.complete(call)?;
        self.record(miss, response)
    }

    fn concurrency(&self) -> usize {
        let n = match self.mode {
            RecordMode::Replay => self.recorded_concurrency.unwrap_or(1),
            _ => self.inner.as_ref().map_or(1, |b| b.concurrency()),
        };
        n.clamp(1, MAX_CONCURRENCY)
    }

    fn complete_many(&mut self, calls: &[Call<'_>]) -> Vec<Result<Completion, LlmError>> {
        if self.mode == RecordMode::Live {
            return match &mut self.inner {
                Some(inner) => inner.complete_many(calls),
                None => calls
                    .iter()
                    .map(|_| Err(cassette_error(&self.path, "live mode needs a backend")))
                    .collect(),
            };
        }
        let mut answers: Vec<Option<Result<Completion, LlmError>>> =
            Vec::with_capacity(calls.len());
        let mut misses = Vec::new();
        for (index, call) in calls.iter().enumerate() {
            let answer = match call.request() {
                Ok(request) => match self.replay(index, request) {
                    Lookup::Answered(answer) => Some(answer),
                    Lookup::Miss(miss) => {
                        misses.push(miss);
                        None
                    }
                },
                Err(e) => Some(Err(e.into())),
            };
            answers.push(answer);
        }
        if !misses.is_empty() {
            let forwarded: Vec<Call<'_>> = misses
                .iter()
                .map(|m| Call {
                    state: calls[m.index].state,
                    prompts: calls[m.index].prompts,
                    settings: calls[m.index].settings,
                })
                .collect();
            let stands_in = self.stands_in();
            let answering = if stands_in {
                self.stand_in.as_mut()
            } else {
                self.inner.as_mut()
            };
            let replies = match answering {
                Some(b) => b.complete_many(&forwarded),
                None => Vec::new(),
            };
            let mut replies = replies.into_iter();
            // Recorded in call order, whatever order the replies arrived in.
            for miss in misses {
                let index = miss.index;
                let answer = match replies.next() {
                    Some(Ok(response)) if stands_in => Ok(self.stand_in_reply(response)),
                    Some(Ok(response)) => self.record(miss, response),
                    Some(Err(e)) => Err(e),
                    None => Err(cassette_error(&self.path, "recording needs a live backend")),
                };
                answers[index] = Some(answer);
            }
        }
        answers
            .into_iter()
            .map(|a| a.unwrap_or_else(|| Err(cassette_error(&self.path, "a call went unanswered"))))
            .collect()
    }

    fn stats(&self) -> serde_json::Value {
        let mut stats = serde_json::json!({
            "recorded_now": self.recorded_count,
            "calls": self.calls,
            "inner": self.inner.as_ref().map(|b| b.stats()),
        });
        if let (Some(stand_in), Some(map)) = (&self.stand_in, stats.as_object_mut()) {
            map.insert("stand_in_answers".into(), self.stand_in_answers.into());
            map.insert("stand_in".into(), stand_in.stats());
        }
        stats
    }

    fn finish(&mut self) -> Result<(), LlmError> {
        if self.fresh.is_empty() {
            return Ok(());
        }
        self.appender = None;
        // Re-read everything on disk (other runs may have appended too), then write it back
        // sorted by run and call index through a temporary file.
        let text = std::fs::read_to_string(&self.path)
            .map_err(|e| cassette_error(&self.path, e.to_string()))?;
        let mut lines: Vec<(String, u64, String)> = Vec::new();
        let mut header = None;
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            if i == 0 {
                header = Some(line.to_string());
                continue;
            }
            let it: Interaction = serde_json::from_str(line).map_err(|e| {
                cassette_error(
                    &self.path,
                    format!("line {}: corrupt interaction ({e})", i + 1),
                )
            })?;
            lines.push((it.run.clone(), it.n, line.to_string()));
        }
        lines.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
        lines.dedup_by(|a, b| a.2 == b.2);
        let mut out =
            header.unwrap_or_else(|| serde_json::to_string(&self.header).unwrap_or_default());
        out.push('\n');
        for (_, _, l) in lines {
            out.push_str(&l);
            out.push('\n');
        }
        crate::io::write_atomic(&self.path, out.as_bytes())
            .map_err(|e| cassette_error(&self.path, e.to_string()))?;
        self.fresh.clear();
        if let Some(inner) = &mut self.inner {
            inner.finish()?;
        }
        Ok(())
    }
}

/// Joins the cassettes `dir/*.jsonl` (a sweep's per-run cassettes; `out` itself is skipped)
/// into one cassette at `out`, interactions sorted by run and call index, the header taken
/// from the first file. Runs keep their labels, so the joined file replays any of them.
/// Returns the number of interactions written.
pub fn merge_files(dir: &Path, out: &Path) -> Result<usize, LlmError> {
    let entries = std::fs::read_dir(dir).map_err(|e| cassette_error(dir, e.to_string()))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "jsonl") && p.file_name() != out.file_name())
        .collect();
    paths.sort();
    let mut header: Option<String> = None;
    let mut lines: Vec<(String, u64, String)> = Vec::new();
    for p in &paths {
        let mut c = CassetteBackend::open(p, RecordMode::Replay, None, "", BTreeMap::new())?;
        if header.is_none() {
            c.header.templates = c.recorded_templates.take().unwrap_or_default();
            c.header.concurrency = c.recorded_concurrency;
            header = Some(serde_json::to_string(&c.header).unwrap_or_default());
        }
        for it in c.recorded() {
            let line = serde_json::to_string(it)
                .map_err(|e| cassette_error(p, format!("cannot re-encode: {e}")))?;
            lines.push((it.run.clone(), it.n, line));
        }
    }
    lines.sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
    let mut text = header.unwrap_or_default();
    text.push('\n');
    for (_, _, l) in &lines {
        text.push_str(l);
        text.push('\n');
    }
    crate::io::write_atomic(out, text.as_bytes())
        .map_err(|e| cassette_error(out, e.to_string()))?;
    Ok(lines.len())
}
