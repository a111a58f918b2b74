//! The MCAP writer of recordings: ros2 profile, `ros2msg` schemas, CDR messages,
//! zstd chunks closed at a bounded interval.

use super::reader::{RECORDER_METADATA, SEQUENCE_CONSECUTIVE};
use super::rosbag2::OfferedQos;
use super::{encode_cdr, schemas, RecordError, RecordResult};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::time::{Duration, Instant};

/// How a [`Recorder`] writes.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Close the open chunk (compress it and write it out) when this much time has
    /// passed since the last one, at the next write or [`Recorder::flush_if_due`]:
    /// the most a SIGKILL can lose; zstd then runs on the writing thread and streams
    /// its blocks to the file as they fill. `None`: by size only (replay output, whose
    /// chunk layout must not depend on the wall clock), zstd on worker threads.
    pub flush_interval: Option<Duration>,
    /// Uncompressed chunk size that closes a chunk, bytes.
    pub chunk_size: u64,
    /// zstd level (default 3; replay's output takes 1, see `replay`). Every zstd
    /// reader decodes any level.
    pub compression_level: u32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_interval: Some(Duration::from_millis(500)),
            chunk_size: 1 << 20,
            compression_level: 3,
        }
    }
}

/// A channel of a [`Recorder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ChannelId(u16);

/// Writes ROS 2 messages to an MCAP file.
pub struct Recorder<W: Write + Seek = BufWriter<File>> {
    writer: mcap::Writer<W>,
    schemas: HashMap<String, u16>,
    channels: HashMap<(String, String), ChannelId>,
    sequence: HashMap<ChannelId, u32>,
    buf: Vec<u8>,
    options: RecorderOptions,
    last_flush: Instant,
    messages: u64,
    path: String,
    /// Per channel, in creation order: what a bag's metadata.yaml lists.
    topics: Vec<BagTopic>,
    /// Messages per channel (index of `topics`).
    topic_counts: HashMap<ChannelId, u64>,
    /// First and last log time written, ns.
    time_range: Option<(u64, u64)>,
    /// A rosbag2 bag directory: its path and the MCAP file's name in it.
    bag: Option<(std::path::PathBuf, String)>,
}

/// A topic of a bag, as its metadata.yaml describes it.
#[derive(Debug, Clone)]
struct BagTopic {
    channel: ChannelId,
    name: String,
    type_name: String,
    offered_qos_profiles: String,
    type_hash: String,
}

impl Recorder<BufWriter<File>> {
    /// Creates (truncates) the MCAP file `path`.
    ///
    /// # Errors
    /// The file cannot be created; the MCAP header cannot be written.
    pub fn create(path: &Path, options: RecorderOptions) -> RecordResult<Self> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let mut r = Self::new(BufWriter::new(file), options)?;
        r.path = path.display().to_string();
        Ok(r)
    }

    /// Creates the rosbag2 bag directory `dir` (which must not exist, as with `ros2
    /// bag record -o`): the MCAP file `<name>_0.mcap` in it, and at
    /// [`finish`](Self::finish) its `metadata.yaml` ([`super::rosbag2::metadata_yaml`]).
    /// Until then (a killed recorder) the directory has no metadata.yaml; graspkit
    /// reads it all the same, and `ros2 bag reindex` writes one.
    ///
    /// # Errors
    /// `dir` exists or cannot be created; the file cannot be created.
    pub fn create_bag(dir: &Path, options: RecorderOptions) -> RecordResult<Self> {
        let io = |source| RecordError::Io {
            path: dir.display().to_string(),
            source,
        };
        if dir.exists() {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "exists already: a bag is written to a new directory",
            )));
        }
        std::fs::create_dir_all(dir).map_err(io)?;
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty() && *n != "." && *n != "..")
            .unwrap_or("bag");
        let file = format!("{name}_0.mcap");
        let mut r = Self::create(&dir.join(&file), options)?;
        r.metadata(
            "rosbag2",
            BTreeMap::from([(
                "ROS_DISTRO".to_string(),
                super::rosbag2::ROS_DISTRO.to_string(),
            )]),
        )?;
        r.bag = Some((dir.to_path_buf(), file));
        Ok(r)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// A recorder writing to `w`.
    ///
    /// # Errors
    /// The MCAP header cannot be written.
    pub fn new(w: W, options: RecorderOptions) -> RecordResult<Self> {
        let mut mcap_options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!("graspkit {}", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.compression_level)
            .chunk_size(Some(options.chunk_size));
        if options.flush_interval.is_some() {
            // A live recording: single-threaded zstd streams each compressed block
            // (128 KiB of input) to the file as it fills, where zstd's worker threads
            // would hold the whole open chunk in memory, all of it lost to a SIGKILL.
            // (Replay output keeps the worker threads: speed, no crash to survive.)
            mcap_options = mcap_options.compression_threads(0);
        }
        let mut writer = mcap_options.create(w)?;
        // How this recorder numbers and flushes, so a reader of a damaged or
        // unfinished file can count the messages it lost (reader::RECORDER_METADATA).
        writer.write_metadata(&mcap::records::Metadata {
            name: RECORDER_METADATA.into(),
            metadata: BTreeMap::from([
                ("sequence".to_string(), SEQUENCE_CONSECUTIVE.to_string()),
                (
                    "flush_interval_s".to_string(),
                    options
                        .flush_interval
                        .map_or_else(|| "none".to_string(), |d| d.as_secs_f64().to_string()),
                ),
                ("chunk_size".to_string(), options.chunk_size.to_string()),
            ]),
        })?;
        Ok(Recorder {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: HashMap::new(),
            buf: Vec::with_capacity(4096),
            options,
            last_flush: Instant::now(),
            messages: 0,
            path: String::new(),
            topics: Vec::new(),
            topic_counts: HashMap::new(),
            time_range: None,
            bag: None,
        })
    }

    /// Writes a metadata record.
    ///
    /// # Errors
    /// Write failure.
    pub fn metadata(&mut self, name: &str, values: BTreeMap<String, String>) -> RecordResult<()> {
        self.writer.write_metadata(&mcap::records::Metadata {
            name: name.into(),
            metadata: values,
        })?;
        Ok(())
    }

    /// The channel of `topic` with type `type_name` (`pkg/msg/Type` or `pkg/Type`),
    /// adding it (and its schema) on first use, with the channel metadata of rosbag2:
    /// `offered_qos_profiles` (`qos`, the profiles the topic is offered with, see
    /// [`OfferedQos::yaml`]) and `topic_type_hash` (the type's REP 2011 hash,
    /// [`schemas::type_hash`]).
    ///
    /// # Errors
    /// No embedded definition for the type; write failure.
    pub fn channel(
        &mut self,
        topic: &str,
        type_name: &str,
        qos: &[OfferedQos],
    ) -> RecordResult<ChannelId> {
        let full = schemas::full_type_name(type_name);
        if let Some(id) = self.channels.get(&(topic.to_string(), full.clone())) {
            return Ok(*id);
        }
        let schema = match self.schemas.get(&full) {
            Some(id) => *id,
            None => {
                let text = schemas::schema_text(&full)
                    .ok_or_else(|| RecordError::UnknownType(full.clone()))?;
                let id = self.writer.add_schema(&full, "ros2msg", text.as_bytes())?;
                self.schemas.insert(full.clone(), id);
                id
            }
        };
        let hash =
            schemas::type_hash(&full).ok_or_else(|| RecordError::UnknownType(full.clone()))?;
        let qos = OfferedQos::yaml(qos);
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), qos.clone()),
            ("topic_type_hash".to_string(), hash.clone()),
        ]);
        let id = ChannelId(self.writer.add_channel(schema, topic, "cdr", &metadata)?);
        self.topics.push(BagTopic {
            channel: id,
            name: topic.to_string(),
            type_name: full.clone(),
            offered_qos_profiles: qos,
            type_hash: hash,
        });
        self.channels.insert((topic.to_string(), full), id);
        Ok(id)
    }

    /// Writes `msg` on `channel`: `log_time` when it was received or published,
    /// `publish_time` its header stamp (ns since the epoch). Numbers the channel's
    /// messages 1, 2, 3, … in the MCAP `sequence` field (a reader counts the gaps as
    /// lost messages). Closes the chunk when the flush interval has passed.
    ///
    /// # Errors
    /// CDR or write failure.
    pub fn write<T: serde::Serialize>(
        &mut self,
        channel: ChannelId,
        log_time: u64,
        publish_time: u64,
        msg: &T,
    ) -> RecordResult<()> {
        encode_cdr(msg, &mut self.buf)?;
        let seq = self.sequence.entry(channel).or_insert(0);
        *seq = seq.wrapping_add(1);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel.0,
                sequence: *seq,
                log_time,
                publish_time,
            },
            &self.buf,
        )?;
        self.messages += 1;
        *self.topic_counts.entry(channel).or_insert(0) += 1;
        self.time_range = Some(match self.time_range {
            Some((a, b)) => (a.min(log_time), b.max(log_time)),
            None => (log_time, log_time),
        });
        self.flush_if_due()
    }

    /// Closes the open chunk if the flush interval has passed since the last one.
    ///
    /// # Errors
    /// Write failure.
    pub fn flush_if_due(&mut self) -> RecordResult<()> {
        if let Some(p) = self.options.flush_interval {
            if self.last_flush.elapsed() >= p {
                self.flush()?;
            }
        }
        Ok(())
    }

    /// Closes the open chunk and flushes the file.
    ///
    /// # Errors
    /// Write failure.
    pub fn flush(&mut self) -> RecordResult<()> {
        self.writer.flush()?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary and footer and returns the inner writer.
    ///
    /// # Errors
    /// Write failure.
    pub fn finish(mut self) -> RecordResult<W> {
        self.writer.finish()?;
        let path = self.path.clone();
        let mut w = self.writer.into_inner();
        w.flush()
            .map_err(|source| RecordError::Io { path, source })?;
        if let Some((dir, file)) = &self.bag {
            let topics: Vec<super::rosbag2::TopicInfo<'_>> = self
                .topics
                .iter()
                .map(|t| super::rosbag2::TopicInfo {
                    name: &t.name,
                    type_name: &t.type_name,
                    offered_qos_profiles: &t.offered_qos_profiles,
                    type_description_hash: &t.type_hash,
                    message_count: self.topic_counts.get(&t.channel).copied().unwrap_or(0),
                })
                .collect();
            let text = super::rosbag2::metadata_yaml(file, &topics, self.time_range);
            let yaml = dir.join("metadata.yaml");
            std::fs::write(&yaml, text).map_err(|source| RecordError::Io {
                path: yaml.display().to_string(),
                source,
            })?;
        }
        Ok(w)
    }
}
