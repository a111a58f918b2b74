//! Reading recordings, finished or not: a record-by-record scan that recovers every
//! complete chunk of a file cut short (a SIGKILLed recorder: no summary, no footer)
//! and reports what it could not read, instead of failing or panicking.
//!
//! MCAP files written by graspkit, by `ros2 bag record -s mcap` (a rosbag2 directory
//! with `metadata.yaml` and `.mcap` files, or a bare `.mcap`) and by other ros2-profile
//! writers are read the same way: schemas and channels give each message its topic
//! and type.

use super::{RecordError, RecordResult};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// The MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const OP_CHUNK: u8 = 0x06;
/// A chunk claiming more than this uncompressed is treated as damaged, not
/// allocated; an incomplete chunk is decompressed up to this much.
const MAX_CHUNK_UNCOMPRESSED: u64 = 1 << 30;

/// Name of the metadata record in which graspkit's recorder describes how it writes
/// (`writer::Recorder`): its sequence numbering and flush interval.
pub const RECORDER_METADATA: &str = "graspkit.recorder";
/// `sequence` value of [`RECORDER_METADATA`]: every channel's messages are numbered
/// 1, 2, 3, … in the MCAP `sequence` field, so a gap is a count of lost messages.
pub const SEQUENCE_CONSECUTIVE: &str = "per_channel_consecutive_from_1";

/// One message of a recording.
#[derive(Debug, Clone, Copy)]
pub struct RecordedMessage<'a> {
    /// Topic of its channel.
    pub topic: &'a str,
    /// Schema name (`pkg/msg/Type` in ros2 files), empty without a schema.
    pub schema: &'a str,
    /// Message encoding of its channel (`cdr`).
    pub encoding: &'a str,
    /// Log time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// The encoded message.
    pub data: &'a [u8],
}

/// What a read found: what was recovered, what is known to be lost and whether more
/// may be lost than can be counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadReport {
    /// Files read (several for a rosbag2 directory split in parts).
    pub files: usize,
    /// Messages delivered (recovered).
    pub messages: u64,
    /// Complete chunks whose messages were delivered.
    pub chunks: u64,
    /// Chunks that failed to decompress, failed their CRC or held a malformed
    /// record: none of their messages is delivered.
    pub damaged_chunks: u64,
    /// Incomplete chunks at the end of a file (a recorder killed before closing its
    /// chunk, or a file cut short) whose readable start was decoded.
    pub partial_chunks: u64,
    /// Messages delivered from the readable start of incomplete chunks (counted in
    /// `messages` too).
    pub partial_chunk_messages: u64,
    /// Records outside chunks that could not be parsed (skipped).
    pub damaged_records: u64,
    /// Messages on a channel never defined (skipped).
    pub orphan_messages: u64,
    /// Messages known to be lost, counted exactly: from the summary statistics of a
    /// finished file; in an unfinished one from the message indexes that follow
    /// damaged chunks and from gaps in the per-channel sequence numbers of a graspkit
    /// recording ([`SEQUENCE_CONSECUTIVE`]). Orphan messages are not included.
    pub lost_messages: u64,
    /// `lost_messages` by topic (`channel N` when the channel record was lost too).
    pub lost_by_topic: BTreeMap<String, u64>,
    /// Whether messages may be lost that `lost_messages` cannot count: the rest of an
    /// incomplete chunk, a damaged chunk without message index, messages a killed
    /// recorder still held in memory (any unfinished file). The file does not say
    /// how many; `last_log_time` and `flush_interval_s` bound when.
    pub lost_uncounted: bool,
    /// Log time of the last message delivered (the latest), ns.
    pub last_log_time: Option<u64>,
    /// The recorder's chunk flush interval, s, when the file says
    /// ([`RECORDER_METADATA`]): a killed graspkit recorder lost at most about this
    /// much recorded time after `last_log_time`.
    pub flush_interval_s: Option<f64>,
    /// Whether the file ends with a footer (was finished).
    pub finished: bool,
    /// Bytes of the incomplete record at the end of an unfinished or truncated file
    /// (an incomplete chunk's readable start is decoded all the same:
    /// `partial_chunks`).
    pub truncated_bytes: u64,
    /// Whether the truncated tail starts inside a chunk.
    pub truncated_in_chunk: bool,
    /// Metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Descriptions of what was damaged (first few).
    pub problems: Vec<String>,
}

impl ReadReport {
    /// Whether anything was damaged, unfinished or skipped.
    pub fn is_complete(&self) -> bool {
        self.finished
            && self.damaged_chunks == 0
            && self.damaged_records == 0
            && self.truncated_bytes == 0
            && self.orphan_messages == 0
            && self.lost_messages == 0
            && !self.lost_uncounted
    }

    fn problem(&mut self, p: String) {
        if self.problems.len() < 20 {
            self.problems.push(p);
        }
    }

    /// A one-line description of what was recovered and what was lost, or `None`
    /// for a complete read.
    pub fn damage_summary(&self) -> Option<String> {
        let mut parts = Vec::new();
        if !self.finished {
            parts.push("unfinished file (no footer)".to_string());
        }
        if self.partial_chunks > 0 {
            parts.push(format!(
                "{} incomplete chunk(s) at the end: {} messages recovered from the readable start, the rest lost",
                self.partial_chunks, self.partial_chunk_messages
            ));
        }
        if self.truncated_bytes > 0 {
            parts.push(format!(
                "{} bytes at the end unreadable",
                self.truncated_bytes
            ));
        }
        if self.damaged_chunks > 0 {
            parts.push(format!("{} damaged chunks skipped", self.damaged_chunks));
        }
        if self.damaged_records > 0 {
            parts.push(format!("{} damaged records skipped", self.damaged_records));
        }
        if self.orphan_messages > 0 {
            parts.push(format!(
                "{} messages on undefined channels skipped",
                self.orphan_messages
            ));
        }
        if self.lost_messages > 0 || self.lost_uncounted || !parts.is_empty() {
            let by_topic: Vec<String> = self
                .lost_by_topic
                .iter()
                .map(|(t, n)| format!("{t} {n}"))
                .collect();
            parts.push(format!(
                "{} recovered, {}{} lost{}",
                self.messages,
                self.lost_messages,
                if self.lost_uncounted { " known" } else { "" },
                if by_topic.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", by_topic.join(", "))
                }
            ));
        }
        if self.lost_uncounted {
            let when = match self.last_log_time {
                Some(t) => format!(
                    "after the last recovered message (log time {}.{:09} s)",
                    t / 1_000_000_000,
                    t % 1_000_000_000
                ),
                None => "(no message recovered)".to_string(),
            };
            let bound = match self.flush_interval_s {
                Some(f) => format!(
                    "; the recorder closed a chunk at least every {f} s, which bounds the lost span"
                ),
                None => String::new(),
            };
            parts.push(format!(
                "more messages not in the file may be lost {when}: the file cannot say how many{bound}"
            ));
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }

    /// The report as JSON (the `read` object of `graspkit replay --json`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "files": self.files,
            "finished": self.finished,
            "messages": self.messages,
            "chunks": self.chunks,
            "damaged_chunks": self.damaged_chunks,
            "partial_chunks": self.partial_chunks,
            "partial_chunk_messages": self.partial_chunk_messages,
            "damaged_records": self.damaged_records,
            "orphan_messages": self.orphan_messages,
            "lost_messages": self.lost_messages,
            "lost_by_topic": self.lost_by_topic,
            "lost_uncounted": self.lost_uncounted,
            "last_log_time_ns": self.last_log_time,
            "flush_interval_s": self.flush_interval_s,
            "truncated_bytes": self.truncated_bytes,
            "truncated_in_chunk": self.truncated_in_chunk,
            "problems": self.problems,
        })
    }
}

#[derive(Default)]
struct Channels {
    schemas: HashMap<u16, String>,
    /// id → (topic, schema id, encoding)
    channels: HashMap<u16, (String, u16, String)>,
}

/// Per-channel messages seen (delivered or orphan) in one file, to count sequence
/// gaps.
#[derive(Default, Clone, Copy)]
struct Delivered {
    count: u64,
    max_sequence: u32,
    /// Ordinal of the last top-level record (chunk) a message came from.
    last_record: u64,
}

/// A chunk whose messages were not delivered, and its message-index counts.
struct LostChunk {
    /// Ordinal of its top-level record.
    record: u64,
    /// Entries of the message indexes that follow it, by channel.
    indexed: BTreeMap<u16, u64>,
    /// Whether every message index of it was read (none damaged).
    index_intact: bool,
}

/// State of the read of one file.
#[derive(Default)]
struct FileScan {
    ch: Channels,
    delivered: HashMap<u16, Delivered>,
    messages: u64,
    orphans: u64,
    /// Ordinal of the current top-level record.
    record: u64,
    /// The statistics record of the summary, once read.
    statistics: Option<mcap::records::Statistics>,
    /// Chunks whose messages were not delivered.
    lost_chunks: Vec<LostChunk>,
    /// Whether the previous record was a lost chunk or one of its message indexes.
    after_lost_chunk: bool,
    /// The recorder's metadata ([`RECORDER_METADATA`]), once read.
    recorder: Option<BTreeMap<String, String>>,
    /// Whether messages may be lost that cannot be counted.
    uncounted: bool,
}

impl FileScan {
    fn deliver(
        &mut self,
        header: &mcap::records::MessageHeader,
        data: &[u8],
        report: &mut ReadReport,
        f: &mut dyn FnMut(RecordedMessage<'_>),
    ) {
        // Orphans count as seen for the sequence gaps: they are skipped, not lost.
        let d = self.delivered.entry(header.channel_id).or_default();
        d.count += 1;
        d.max_sequence = d.max_sequence.max(header.sequence);
        d.last_record = self.record;
        let Some((topic, schema, encoding)) = self.ch.channels.get(&header.channel_id) else {
            report.orphan_messages += 1;
            self.orphans += 1;
            return;
        };
        let schema = self.ch.schemas.get(schema).map_or("", String::as_str);
        report.messages += 1;
        self.messages += 1;
        report.last_log_time = Some(report.last_log_time.unwrap_or(0).max(header.log_time));
        f(RecordedMessage {
            topic,
            schema,
            encoding,
            log_time: header.log_time,
            publish_time: header.publish_time,
            data,
        });
    }

    fn topic(&self, channel: u16) -> String {
        self.ch
            .channels
            .get(&channel)
            .map_or_else(|| format!("channel {channel}"), |c| c.0.clone())
    }
}

impl Channels {
    /// Registers a schema or channel record; `false` for other records.
    fn register(&mut self, record: &mcap::records::Record<'_>) -> bool {
        use mcap::records::Record;
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name.clone());
                true
            }
            Record::Channel(c) => {
                self.channels.insert(
                    c.id,
                    (c.topic.clone(), c.schema_id, c.message_encoding.clone()),
                );
                true
            }
            _ => false,
        }
    }
}

/// Reads every message of the MCAP bytes `buf`, in file order, calling `f` for each.
/// Damage does not stop the read: what could be read is delivered and the
/// [`ReadReport`] says what could not.
///
/// # Errors
/// Only when `buf` is not an MCAP file at all (no magic).
pub fn read_messages(
    buf: &[u8],
    mut f: impl FnMut(RecordedMessage<'_>),
) -> Result<ReadReport, String> {
    let mut report = ReadReport {
        files: 1,
        ..ReadReport::default()
    };
    read_into(buf, &mut f, &mut report, true)?;
    Ok(report)
}

/// Reads the file `buf` record by record into `report`, delivering its messages to
/// `f`; with `decode_chunks` false only the records outside chunks (metadata) are
/// read and no loss is counted.
fn read_into(
    buf: &[u8],
    f: &mut dyn FnMut(RecordedMessage<'_>),
    report: &mut ReadReport,
    decode_chunks: bool,
) -> Result<(), String> {
    check_magic(buf)?;
    let mut scan = FileScan::default();
    summary_channels(buf, &mut scan.ch);
    let mut pos = MAGIC.len();
    while pos < buf.len() {
        scan.record += 1;
        if !scan.next_record(buf, &mut pos, report, f, decode_chunks) {
            break;
        }
    }
    if decode_chunks {
        scan.count_lost(report);
    }
    Ok(())
}

/// An error unless `buf` starts with the MCAP magic, saying what it is instead.
fn check_magic(buf: &[u8]) -> Result<(), String> {
    if buf.len() >= MAGIC.len() && &buf[..MAGIC.len()] == MAGIC {
        return Ok(());
    }
    Err(if buf.is_empty() {
        "empty file, not MCAP".to_string()
    } else if MAGIC.starts_with(&buf[..buf.len().min(MAGIC.len())]) {
        format!(
            "{} bytes: truncated before the end of the MCAP magic",
            buf.len()
        )
    } else {
        "not an MCAP file (no MCAP magic at the start)".to_string()
    })
}

impl FileScan {
    /// Reads the top-level record at `*pos` and moves `*pos` past it; `false` when
    /// nothing more can be read: after the footer, or at an incomplete record at the
    /// end (whose readable start is decoded when it is a chunk).
    fn next_record(
        &mut self,
        buf: &[u8],
        pos: &mut usize,
        report: &mut ReadReport,
        f: &mut dyn FnMut(RecordedMessage<'_>),
        decode_chunks: bool,
    ) -> bool {
        let at = *pos;
        let rest = buf.len() - at;
        if rest < 9 {
            report.truncated_bytes += rest as u64;
            self.uncounted = true;
            report.problem(format!(
                "offset {at}: {rest} bytes, an incomplete record header"
            ));
            return false;
        }
        let op = buf[at];
        let len = u64::from_le_bytes(buf[at + 1..at + 9].try_into().expect("8 bytes"));
        if len > (rest - 9) as u64 {
            self.uncounted = true;
            report.truncated_in_chunk = op == OP_CHUNK;
            report.truncated_bytes += rest as u64;
            if op == OP_CHUNK && decode_chunks {
                partial_chunk(&buf[at + 9..], at, self, report, f);
            } else {
                report.problem(format!(
                    "offset {at}: record (opcode {op:#04x}) of {len} bytes, only {} left",
                    rest - 9
                ));
            }
            return false;
        }
        let body = &buf[at + 9..at + 9 + len as usize];
        *pos = at + 9 + len as usize;
        match mcap::parse_record(op, body) {
            Ok(record) => self.top_level(record, at, report, f, decode_chunks),
            Err(e) => {
                self.unparsable(op, &e, report);
                true
            }
        }
    }

    /// Counts a top-level record that does not parse: a damaged chunk (its messages
    /// lost) or a damaged record; one right after a lost chunk may be one of its
    /// message indexes, so that chunk's indexed count is incomplete.
    fn unparsable(&mut self, op: u8, e: &dyn std::fmt::Display, report: &mut ReadReport) {
        if op == OP_CHUNK {
            self.lose_chunk(report);
        } else {
            report.damaged_records += 1;
            if self.after_lost_chunk {
                if let Some(c) = self.lost_chunks.last_mut() {
                    c.index_intact = false;
                }
            }
            self.after_lost_chunk = false;
        }
        report.problem(format!("record (opcode {op:#04x}): {e}"));
    }

    /// Handles a parsed top-level record at byte `offset`: schemas and channels,
    /// messages, chunks (when `decode_chunks`), the message indexes of a lost chunk,
    /// metadata, statistics; `false` at the footer.
    fn top_level(
        &mut self,
        record: mcap::records::Record<'_>,
        offset: usize,
        report: &mut ReadReport,
        f: &mut dyn FnMut(RecordedMessage<'_>),
        decode_chunks: bool,
    ) -> bool {
        use mcap::records::Record;
        let was_after_lost_chunk = std::mem::take(&mut self.after_lost_chunk);
        if self.ch.register(&record) {
            return true;
        }
        match record {
            Record::Message { header, data } => self.deliver(&header, &data, report, f),
            Record::Chunk { .. } if !decode_chunks => {}
            Record::Chunk { header, data } => self.chunk(&header, &data, offset, report, f),
            Record::MessageIndex(mi) if was_after_lost_chunk => {
                if let Some(c) = self.lost_chunks.last_mut() {
                    *c.indexed.entry(mi.channel_id).or_default() += mi.records.len() as u64;
                }
                self.after_lost_chunk = true;
            }
            Record::Metadata(m) => {
                if m.name == RECORDER_METADATA {
                    self.recorder = Some(m.metadata.clone());
                }
                report.metadata.insert(m.name, m.metadata);
            }
            Record::Statistics(s) => self.statistics = Some(s),
            Record::Footer(_) => {
                report.finished = true;
                return false;
            }
            _ => {}
        }
        true
    }

    /// Delivers the messages of a complete chunk at byte `offset`, or counts it damaged
    /// (none of its messages delivered).
    fn chunk(
        &mut self,
        header: &mcap::records::ChunkHeader,
        data: &[u8],
        offset: usize,
        report: &mut ReadReport,
        f: &mut dyn FnMut(RecordedMessage<'_>),
    ) {
        // Decompress and check the whole chunk before delivering any of it: a
        // chunk whose CRC or a record fails is skipped whole. (Decompressing
        // here, not with mcap's ChunkReader, bounds every allocation by the
        // bytes really decompressed: a damaged record length inside a chunk
        // cannot make it reserve gigabytes.)
        let plain = if header.uncompressed_size > MAX_CHUNK_UNCOMPRESSED {
            Err(format!(
                "chunk claims {} bytes uncompressed",
                header.uncompressed_size
            ))
        } else {
            decompress_chunk(header, data)
        };
        let parsed = plain
            .as_deref()
            .map_err(Clone::clone)
            .and_then(complete_chunk_records);
        match parsed {
            Ok(records) => {
                report.chunks += 1;
                for r in records {
                    if self.ch.register(&r) {
                        continue;
                    }
                    if let mcap::records::Record::Message { header, data } = r {
                        self.deliver(&header, &data, report, f);
                    }
                }
            }
            Err(e) => {
                report.problem(format!("chunk at offset {offset}: {e}"));
                self.lose_chunk(report);
            }
        }
    }

    /// Counts the current record as a damaged chunk whose messages are lost.
    fn lose_chunk(&mut self, report: &mut ReadReport) {
        report.damaged_chunks += 1;
        self.lost_chunks.push(LostChunk {
            record: self.record,
            indexed: BTreeMap::new(),
            index_intact: true,
        });
        self.after_lost_chunk = true;
    }

    /// Counts into `report`, after the scan, the messages the file shows were lost
    /// (from the statistics of a finished file, else from sequence gaps and the
    /// message indexes of lost chunks) and whether more may be lost; also the
    /// recorder's flush interval.
    fn count_lost(&self, report: &mut ReadReport) {
        if let Some(f) = self
            .recorder
            .as_ref()
            .and_then(|m| m.get("flush_interval_s"))
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v > 0.0)
        {
            report.flush_interval_s = Some(f);
        }
        let mut uncounted = self.uncounted;
        let lost = match self.statistics.as_ref().filter(|_| report.finished) {
            Some(s) => {
                // A finished file counts every message it holds.
                let total = s
                    .message_count
                    .saturating_sub(self.messages)
                    .saturating_sub(self.orphans);
                report.lost_messages += total;
                self.lost_by_statistics(s)
            }
            None => {
                // An unfinished file: a killed recorder may have held messages in memory.
                uncounted |= !report.finished;
                let (lost, more) = self.lost_unfinished();
                uncounted |= more;
                if report.damaged_records > 0 {
                    uncounted = true;
                }
                report.lost_messages += lost.values().sum::<u64>();
                lost
            }
        };
        for (c, n) in lost {
            *report.lost_by_topic.entry(self.topic(c)).or_default() += n;
        }
        report.lost_uncounted |= uncounted;
    }

    /// Messages lost by channel in a finished file: its statistics' counts minus the
    /// messages seen.
    fn lost_by_statistics(&self, s: &mcap::records::Statistics) -> BTreeMap<u16, u64> {
        let mut lost = BTreeMap::new();
        for (c, n) in &s.channel_message_counts {
            let got = self.delivered.get(c).map_or(0, |d| d.count);
            if *n > got {
                lost.insert(*c, n - got);
            }
        }
        lost
    }

    /// Messages lost by channel in an unfinished file, counted from the sequence gaps
    /// of a graspkit recording ([`SEQUENCE_CONSECUTIVE`]) and the message indexes of
    /// lost chunks, and whether more may be lost than these count.
    fn lost_unfinished(&self) -> (BTreeMap<u16, u64>, bool) {
        let mut lost: BTreeMap<u16, u64> = BTreeMap::new();
        let mut uncounted = false;
        let consecutive = self
            .recorder
            .as_ref()
            .and_then(|m| m.get("sequence"))
            .is_some_and(|v| v == SEQUENCE_CONSECUTIVE);
        if consecutive {
            // Numbered 1, 2, 3, … per channel: every number below the highest one
            // delivered and not delivered is a lost message, wherever it was.
            for (c, d) in &self.delivered {
                let gap = u64::from(d.max_sequence).saturating_sub(d.count);
                if gap > 0 {
                    *lost.entry(*c).or_default() += gap;
                }
            }
        }
        for chunk in &self.lost_chunks {
            uncounted |= !chunk.index_intact || (chunk.indexed.is_empty() && !consecutive);
            for (c, n) in &chunk.indexed {
                // Already counted by the gap when the channel has a later message.
                let counted_by_gap = consecutive
                    && self
                        .delivered
                        .get(c)
                        .is_some_and(|d| d.last_record > chunk.record);
                if !counted_by_gap {
                    *lost.entry(*c).or_default() += n;
                }
            }
            if consecutive && chunk.indexed.is_empty() {
                // Messages of channels with no later message are not in the gaps.
                uncounted = true;
            }
        }
        (lost, uncounted)
    }
}

/// The records of a decompressed chunk, or why it is damaged (a record malformed or
/// running past the chunk's end).
fn complete_chunk_records(plain: &[u8]) -> Result<Vec<mcap::records::Record<'_>>, String> {
    match chunk_records(plain) {
        (records, RecordsEnd::Complete) => Ok(records),
        (_, RecordsEnd::Incomplete(at)) => Err(format!(
            "a record at byte {at} of the uncompressed chunk runs past its end"
        )),
        (_, RecordsEnd::Malformed(at, e)) => Err(format!("record at byte {at} of the chunk: {e}")),
    }
}

/// Registers the schemas and channels of a finished file's summary section before
/// the data is read: writers put them in the chunk where each is first used, so a
/// damaged first chunk would otherwise leave every later message without a channel.
/// Nothing happens for a file without a valid footer.
fn summary_channels(buf: &[u8], ch: &mut Channels) {
    const FOOTER: usize = 9 + 20;
    let Some(at) = buf.len().checked_sub(MAGIC.len() + FOOTER) else {
        return;
    };
    if at < MAGIC.len() || &buf[buf.len() - MAGIC.len()..] != MAGIC || buf[at] != 0x02 {
        return;
    }
    let Ok(mcap::records::Record::Footer(footer)) =
        mcap::parse_record(0x02, &buf[at + 9..at + FOOTER])
    else {
        return;
    };
    let start = usize::try_from(footer.summary_start).unwrap_or(usize::MAX);
    if footer.summary_start == 0 || start < MAGIC.len() || start > at {
        return;
    }
    for r in &chunk_records(&buf[start..at]).0 {
        ch.register(r);
    }
}

/// How a record scan of uncompressed chunk bytes ended.
enum RecordsEnd {
    /// At the end of the bytes, on a record boundary.
    Complete,
    /// A record at this offset runs past the end.
    Incomplete(usize),
    /// A record at this offset is malformed.
    Malformed(usize, String),
}

/// The records of uncompressed chunk bytes, up to the first incomplete or malformed
/// one.
fn chunk_records(plain: &[u8]) -> (Vec<mcap::records::Record<'_>>, RecordsEnd) {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < plain.len() {
        let rest = plain.len() - pos;
        if rest < 9 {
            return (out, RecordsEnd::Incomplete(pos));
        }
        let op = plain[pos];
        let len = u64::from_le_bytes(plain[pos + 1..pos + 9].try_into().expect("8 bytes"));
        if len > (rest - 9) as u64 {
            return (out, RecordsEnd::Incomplete(pos));
        }
        let body = &plain[pos + 9..pos + 9 + len as usize];
        match mcap::parse_record(op, body) {
            Ok(r) => out.push(r),
            Err(e) => return (out, RecordsEnd::Malformed(pos, e.to_string())),
        }
        pos += 9 + len as usize;
    }
    (out, RecordsEnd::Complete)
}

/// The fields of a chunk header and where its data starts, from the body of a chunk
/// record (complete or not); `None` when the header itself is cut.
fn chunk_header(body: &[u8]) -> Option<(mcap::records::ChunkHeader, usize)> {
    let u64_at = |i: usize| -> Option<u64> {
        Some(u64::from_le_bytes(body.get(i..i + 8)?.try_into().ok()?))
    };
    let u32_at = |i: usize| -> Option<u32> {
        Some(u32::from_le_bytes(body.get(i..i + 4)?.try_into().ok()?))
    };
    let message_start_time = u64_at(0)?;
    let message_end_time = u64_at(8)?;
    let uncompressed_size = u64_at(16)?;
    let uncompressed_crc = u32_at(24)?;
    let name_len = u32_at(28)? as usize;
    let name = body.get(32..32usize.checked_add(name_len)?)?;
    let compression = String::from_utf8(name.to_vec()).ok()?;
    let at = 32 + name_len;
    let compressed_size = u64_at(at)?;
    Some((
        mcap::records::ChunkHeader {
            message_start_time,
            message_end_time,
            uncompressed_size,
            uncompressed_crc,
            compression,
            compressed_size,
        },
        at + 8,
    ))
}

/// Recovers the messages of an incomplete chunk at the end of a file: the bytes
/// present are decompressed as a stream and every complete record delivered, up to
/// the first incomplete one.
///
/// The mcap writer streams a chunk's compressed data to the file behind a
/// placeholder header (record length, sizes and CRC all ones) and writes the real
/// header only when it closes the chunk, so the chunk a killed recorder was writing
/// looks like this; a finished file cut short has a real header instead.
fn partial_chunk(
    body: &[u8],
    offset: usize,
    scan: &mut FileScan,
    report: &mut ReadReport,
    f: &mut dyn FnMut(RecordedMessage<'_>),
) {
    use mcap::records::Record;
    let Some((header, data_start)) = chunk_header(body) else {
        report.problem(format!(
            "offset {offset}: an incomplete chunk, its header cut ({} bytes)",
            body.len()
        ));
        return;
    };
    let placeholder = header.uncompressed_size == u64::MAX || header.compressed_size == u64::MAX;
    let data = &body[data_start..];
    let data = &data[..data
        .len()
        .min(usize::try_from(header.compressed_size).unwrap_or(usize::MAX))];
    let limit = header.uncompressed_size.min(MAX_CHUNK_UNCOMPRESSED);
    let (plain, why) = decompress_prefix(&header.compression, data, limit);
    let (records, end) = chunk_records(&plain);
    let before = report.messages;
    for r in records {
        if scan.ch.register(&r) {
            continue;
        }
        if let Record::Message { header, data } = r {
            scan.deliver(&header, &data, report, f);
        }
    }
    let used_plain = match end {
        RecordsEnd::Complete => plain.len(),
        RecordsEnd::Incomplete(at) | RecordsEnd::Malformed(at, _) => at,
    };
    let got = report.messages - before;
    report.partial_chunks += 1;
    report.partial_chunk_messages += got;
    let what = if placeholder {
        "an unfinished chunk (placeholder header: the writer never closed it)".to_string()
    } else {
        format!(
            "a chunk cut short ({} of {} compressed bytes present)",
            data.len(),
            header.compressed_size
        )
    };
    let mut p = format!(
        "offset {offset}: {what}: {got} messages recovered from its first {used_plain} uncompressed bytes"
    );
    if let RecordsEnd::Malformed(at, e) = &end {
        p.push_str(&format!(", then a malformed record at byte {at}: {e}"));
    }
    if let Some(why) = why {
        p.push_str(&format!(" ({why})"));
    }
    report.problem(p);
}

/// Decompresses as much of `data` as decodes, at most `limit` bytes, and why it
/// stopped early (`None` at the end of the stream).
fn decompress_prefix(compression: &str, data: &[u8], limit: u64) -> (Vec<u8>, Option<String>) {
    use std::io::Read;
    let mut out = Vec::new();
    let r = match compression {
        "" => {
            let n = data.len().min(usize::try_from(limit).unwrap_or(usize::MAX));
            out.extend_from_slice(&data[..n]);
            Ok(())
        }
        "zstd" => match zstd::stream::read::Decoder::new(data) {
            Ok(d) => d.take(limit).read_to_end(&mut out).map(|_| ()),
            Err(e) => Err(e),
        },
        "lz4" => lz4_flex::frame::FrameDecoder::new(data)
            .take(limit)
            .read_to_end(&mut out)
            .map(|_| ()),
        other => {
            return (
                out,
                Some(format!("unsupported chunk compression `{other}`")),
            )
        }
    };
    (out, r.err().map(|e| format!("{compression}: {e}")))
}

/// The uncompressed records of a chunk, CRC checked.
fn decompress_chunk(header: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    let size = header.uncompressed_size;
    if !matches!(header.compression.as_str(), "" | "zstd" | "lz4") {
        return Err(format!(
            "unsupported chunk compression `{}`",
            header.compression
        ));
    }
    // One byte more than the header says, to tell a longer stream.
    let (plain, err) = decompress_prefix(&header.compression, data, size + 1);
    if let Some(e) = err {
        return Err(e);
    }
    if plain.len() as u64 != size {
        return Err(format!(
            "{} bytes uncompressed, the chunk header says {size}",
            plain.len()
        ));
    }
    // A CRC of 0 means "not computed".
    if header.uncompressed_crc != 0 && crc32fast::hash(&plain) != header.uncompressed_crc {
        return Err("uncompressed CRC mismatch".into());
    }
    Ok(plain)
}

/// The files of an input, in order: the file itself, or those of a rosbag2 directory
/// (its `metadata.yaml` lists them; without it, its `.mcap`, `.mcap.zstd`, `.db3` and
/// `.db3.zstd` files sorted by name). Each is read by what it holds, not by its
/// name: MCAP, SQLite (rosbag2's `sqlite3` storage), either one zstd-compressed
/// whole (rosbag2's `compression_mode: file`).
///
/// # Errors
/// A missing path, a directory without bag files, an unreadable metadata.yaml, a
/// compression rosbag2 does not write.
pub fn input_files(path: &Path) -> RecordResult<Vec<PathBuf>> {
    let io = |source| RecordError::Io {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let yaml = path.join("metadata.yaml");
    if yaml.is_file() {
        let text = std::fs::read_to_string(&yaml).map_err(|source| RecordError::Io {
            path: yaml.display().to_string(),
            source,
        })?;
        let files = rosbag2_files(&text).map_err(|message| RecordError::Format {
            path: yaml.display().to_string(),
            message,
        })?;
        if !files.is_empty() {
            return Ok(files.into_iter().map(|f| path.join(f)).collect());
        }
    }
    let bag_file = |p: &Path| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        [".mcap", ".mcap.zstd", ".db3", ".db3.zstd"]
            .iter()
            .any(|e| name.ends_with(e))
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| bag_file(p))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(RecordError::Format {
            path: path.display().to_string(),
            message: "a directory with no .mcap or .db3 file (not a rosbag2 bag)".into(),
        });
    }
    Ok(files)
}

/// `rosbag2_bagfile_information.relative_file_paths` of a rosbag2 metadata.yaml, and
/// a check that its storage and compression are ones rosbag2 writes.
fn rosbag2_files(text: &str) -> Result<Vec<String>, String> {
    #[derive(serde::Deserialize)]
    struct Meta {
        rosbag2_bagfile_information: Info,
    }
    #[derive(serde::Deserialize)]
    struct Info {
        #[serde(default)]
        storage_identifier: String,
        #[serde(default)]
        relative_file_paths: Vec<String>,
        #[serde(default)]
        compression_format: String,
        #[serde(default)]
        compression_mode: String,
    }
    // Unknown keys are the rest of rosbag2's metadata: ignore them.
    let m: Meta = serde_saphyr::from_str(text).map_err(|e| e.to_string())?;
    let info = m.rosbag2_bagfile_information;
    if !matches!(info.storage_identifier.as_str(), "" | "mcap" | "sqlite3") {
        return Err(format!(
            "storage_identifier `{}`: only rosbag2's mcap and sqlite3 storage are read",
            info.storage_identifier
        ));
    }
    let mode = info.compression_mode.to_ascii_lowercase();
    let format = info.compression_format.to_ascii_lowercase();
    if !matches!(mode.as_str(), "" | "none") && !matches!(format.as_str(), "" | "zstd") {
        return Err(format!(
            "compression_format `{}`: rosbag2 compresses with zstd only",
            info.compression_format
        ));
    }
    Ok(info.relative_file_paths)
}

/// The zstd frame magic (`28 B5 2F FD`): a whole file or one message compressed
/// by rosbag2 (`compression_mode: file` or `message`). A CDR message starts with its
/// encapsulation header (`00 0x`), never with this.
const ZSTD_MAGIC: [u8; 4] = [0x28, 0xb5, 0x2f, 0xfd];
/// SQLite's file header: rosbag2's `sqlite3` storage.
const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// Decompresses a zstd-compressed file (as much as decodes: a file cut short gives
/// its readable start, whose MCAP records are then recovered as usual).
fn decompress_file(data: &[u8], report: &mut ReadReport) -> Vec<u8> {
    use std::io::Read as _;
    let mut out = Vec::new();
    let result = zstd::stream::read::Decoder::new(data)
        .and_then(|d| d.take(MAX_FILE_UNCOMPRESSED).read_to_end(&mut out));
    if let Err(e) = result {
        report.problem(format!(
            "zstd-compressed file: {e} after {} bytes decompressed",
            out.len()
        ));
    }
    out
}

/// A decompressed file bigger than this is cut there (and read as cut).
const MAX_FILE_UNCOMPRESSED: u64 = 1 << 34;

/// Delivers `m` to `f`, its data decompressed first when rosbag2 compressed it
/// (`compression_mode: message`: each message one zstd frame); a frame that does not
/// decompress is delivered as it is (and counted undecodable by its reader).
fn deliver_decompressed(
    m: RecordedMessage<'_>,
    buf: &mut Vec<u8>,
    problems: &mut Vec<String>,
    f: &mut dyn FnMut(RecordedMessage<'_>),
) {
    if !m.data.starts_with(&ZSTD_MAGIC) {
        return f(m);
    }
    buf.clear();
    use std::io::Read as _;
    let ok = zstd::stream::read::Decoder::new(m.data)
        .and_then(|d| d.take(MAX_CHUNK_UNCOMPRESSED).read_to_end(buf))
        .is_ok();
    if ok {
        f(RecordedMessage {
            data: buf.as_slice(),
            ..m
        });
    } else {
        if problems.len() < 5 {
            problems.push(format!(
                "{}: a zstd-compressed message that does not decompress",
                m.topic
            ));
        }
        f(m);
    }
}

/// Reads rosbag2's sqlite3 storage (`topics` and `messages` tables; messages in
/// timestamp order, as `ros2 bag play` plays them): each message's topic and type
/// from `topics`, log and publish time its `timestamp`. A message of a topic not in
/// `topics` is an orphan; a row that cannot be read ends the read of the file
/// (counted as uncounted loss).
fn read_sqlite(
    file: &Path,
    report: &mut ReadReport,
    f: &mut dyn FnMut(RecordedMessage<'_>),
) -> Result<(), String> {
    use rusqlite::{Connection, OpenFlags};
    let conn = Connection::open_with_flags(
        file,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| format!("not a readable SQLite bag: {e}"))?;
    let sql = |e: rusqlite::Error| format!("not a rosbag2 sqlite3 bag: {e}");
    let mut topics: HashMap<i64, (String, String, String)> = HashMap::new();
    {
        let mut stmt = conn
            .prepare("SELECT id, name, type, serialization_format FROM topics")
            .map_err(sql)?;
        let rows = stmt
            .query_map([], |r| Ok((r.get(0)?, (r.get(1)?, r.get(2)?, r.get(3)?))))
            .map_err(sql)?;
        for row in rows {
            let (id, t) = row.map_err(sql)?;
            topics.insert(id, t);
        }
    }
    let mut stmt = conn
        .prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        .map_err(sql)?;
    let mut rows = stmt.query([]).map_err(sql)?;
    loop {
        let row = match rows.next() {
            Ok(Some(row)) => row,
            Ok(None) => break,
            Err(e) => {
                report.problem(format!(
                    "sqlite3 bag: {e}; the rest of the file is not read"
                ));
                report.lost_uncounted = true;
                report.damaged_records += 1;
                return Ok(());
            }
        };
        let read = (
            row.get::<_, i64>(0),
            row.get::<_, i64>(1),
            row.get_ref(2).map(|v| v.as_blob()),
        );
        let (topic_id, timestamp, data) = match read {
            (Ok(t), Ok(s), Ok(Ok(d))) => (t, s, d),
            (t, s, d) => {
                let why = [
                    t.err().map(|e| e.to_string()),
                    s.err().map(|e| e.to_string()),
                ]
                .into_iter()
                .flatten()
                .next()
                .or_else(|| match d {
                    Ok(Err(e)) => Some(e.to_string()),
                    Err(e) => Some(e.to_string()),
                    Ok(Ok(_)) => None,
                })
                .unwrap_or_default();
                report.problem(format!("sqlite3 bag: a message row: {why}"));
                report.damaged_records += 1;
                continue;
            }
        };
        let Some((topic, ty, encoding)) = topics.get(&topic_id) else {
            report.orphan_messages += 1;
            continue;
        };
        let time = timestamp.max(0) as u64;
        report.messages += 1;
        report.last_log_time = Some(report.last_log_time.map_or(time, |t| t.max(time)));
        f(RecordedMessage {
            topic,
            schema: ty,
            encoding,
            log_time: time,
            publish_time: time,
            data,
        });
    }
    report.finished = true;
    Ok(())
}

/// Reads one file of an input (MCAP or SQLite, compressed whole or not) into
/// `report`.
fn read_file(
    file: &Path,
    f: &mut dyn FnMut(RecordedMessage<'_>),
    report: &mut ReadReport,
    decode_chunks: bool,
) -> RecordResult<()> {
    let format = |message: String| RecordError::Format {
        path: file.display().to_string(),
        message,
    };
    let mut buf = std::fs::read(file).map_err(|source| RecordError::Io {
        path: file.display().to_string(),
        source,
    })?;
    let compressed = buf.starts_with(&ZSTD_MAGIC);
    if compressed {
        buf = decompress_file(&buf, report);
    }
    let mut message_buf = Vec::new();
    let mut problems = Vec::new();
    let mut g =
        |m: RecordedMessage<'_>| deliver_decompressed(m, &mut message_buf, &mut problems, f);
    if buf.starts_with(SQLITE_MAGIC) {
        if decode_chunks {
            // SQLite reads a file: a compressed one's content goes to a temporary copy.
            let temp;
            let db = if compressed {
                temp = TempFile::write(&buf).map_err(|e| format(format!("temporary copy: {e}")))?;
                temp.0.as_path()
            } else {
                file
            };
            drop(buf);
            read_sqlite(db, report, &mut g).map_err(format)?;
        } else {
            report.finished = true;
        }
    } else {
        read_into(&buf, &mut g, report, decode_chunks).map_err(format)?;
    }
    for p in problems {
        report.problem(p);
    }
    Ok(())
}

/// A temporary file removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn write(data: &[u8]) -> std::io::Result<TempFile> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let path = std::env::temp_dir().join(format!(
            "graspkit-bag-{}-{}.db3",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::write(&path, data)?;
        Ok(TempFile(path))
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Reads every message of the files of `path` ([`input_files`]) in order.
///
/// # Errors
/// A file that cannot be read or is not MCAP at all.
pub fn read_path(path: &Path, f: impl FnMut(RecordedMessage<'_>)) -> RecordResult<ReadReport> {
    scan_path(path, f, true)
}

/// The metadata records of the files of `path` (chunks are not decompressed).
///
/// # Errors
/// As [`read_path`].
pub fn read_metadata(path: &Path) -> RecordResult<BTreeMap<String, BTreeMap<String, String>>> {
    Ok(scan_path(path, |_| {}, false)?.metadata)
}

fn scan_path(
    path: &Path,
    mut f: impl FnMut(RecordedMessage<'_>),
    decode_chunks: bool,
) -> RecordResult<ReadReport> {
    let mut report = ReadReport::default();
    let mut all_finished = true;
    for file in input_files(path)? {
        report.finished = false;
        read_file(&file, &mut f, &mut report, decode_chunks)?;
        report.files += 1;
        all_finished &= report.finished;
    }
    report.finished = all_finished;
    Ok(report)
}
