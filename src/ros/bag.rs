//! ROS 2 bags as `ros2 bag record -s mcap` writes them (rosbag2, Jazzy).
//!
//! A bag is a folder `<dir>/` holding `metadata.yaml` (rosbag2 `BagMetadata`,
//! version 9) and one MCAP file `<dir>/<name>_0.mcap` (`<name>` is the
//! folder's name) with
//! - header profile `ros2`;
//! - one schema per message type: name `pkg/msg/Type`, encoding `ros2msg`,
//!   data the definition text with dependencies ([`crate::ros::definition`]);
//! - one channel per topic: message encoding `cdr`, channel metadata
//!   `offered_qos_profiles` (the YAML list of the QoS profiles) and
//!   `topic_type_hash`;
//! - messages as CDR with the encapsulation header, log and publish time the
//!   message's stamp (ns);
//! - chunks, message indexes, chunk indexes, statistics and a metadata
//!   record `rosbag2` with `serialized_metadata` (the same BagMetadata) and
//!   `ROS_DISTRO`, all as the `mcap` crate writes them.
//!
//! The bag is written whole or not at all: everything goes into a hidden
//! sibling folder that is renamed onto `<dir>` by [`BagWriter::finish`]; a
//! writer dropped without `finish` (an error, a panic) removes it.
//!
//! Each topic carries its type's REP 2011 hash (`type_description_hash` in
//! the metadata, `topic_type_hash` in the channel), as Jazzy records it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::{encode_cdr, CdrError, RosMessage};

/// Errors of bag writing.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("bag folder {0} already exists (rosbag2 does not overwrite bags either)")]
    Exists(PathBuf),
    #[error("bag folder {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("bag file {path}: MCAP: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("bag: topic {0:?} is not a valid ROS 2 topic name (expected '/' followed by tokens of letters, digits and '_' separated by '/')")]
    TopicName(String),
    #[error("bag: topic {name} added twice (first as {first}, now as {second})")]
    DuplicateTopic {
        name: String,
        first: String,
        second: String,
    },
    #[error("bag: topic {0} does not belong to this bag")]
    ForeignTopic(String),
    #[error("bag: topic {topic}: {source}")]
    Cdr { topic: String, source: CdrError },
    #[error("bag: {0} has no name to derive the MCAP file name from")]
    NoName(PathBuf),
}

/// History policy of a QoS profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum History {
    KeepLast,
    KeepAll,
}

/// Reliability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// Durability policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// A QoS duration; `{0, 0}` is rmw's "unspecified" (the default of the
/// rclcpp profiles, i.e. no deadline, no lifespan, an infinite lease).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QosDuration {
    pub sec: u64,
    pub nsec: u64,
}

/// A QoS profile as rosbag2 stores the offered QoS of a topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Qos {
    pub history: History,
    /// Queue depth (messages) for `KeepLast`.
    pub depth: u32,
    pub reliability: Reliability,
    pub durability: Durability,
    pub deadline: QosDuration,
    pub lifespan: QosDuration,
    /// Liveliness is always `automatic` (what rmw reports for rclcpp's
    /// defaults).
    pub liveliness_lease_duration: QosDuration,
    pub avoid_ros_namespace_conventions: bool,
}

impl Qos {
    /// rclcpp's default (`rmw_qos_profile_default`): keep last 10, reliable,
    /// volatile.
    pub const fn default_profile() -> Self {
        Qos {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration { sec: 0, nsec: 0 },
            lifespan: QosDuration { sec: 0, nsec: 0 },
            liveliness_lease_duration: QosDuration { sec: 0, nsec: 0 },
            avoid_ros_namespace_conventions: false,
        }
    }
    /// `rclcpp::SensorDataQoS`: keep last 5, best effort, volatile.
    pub const fn sensor_data() -> Self {
        let mut q = Self::default_profile();
        q.depth = 5;
        q.reliability = Reliability::BestEffort;
        q
    }
    /// Latched topics (`/tf_static`, `/robot_description`): keep last 1,
    /// reliable, transient local, as tf2_ros and robot_state_publisher offer.
    pub const fn transient_local() -> Self {
        let mut q = Self::default_profile();
        q.depth = 1;
        q.durability = Durability::TransientLocal;
        q
    }
    /// `rclcpp::ClockQoS` of `/clock`: keep last 1, best effort.
    pub const fn clock() -> Self {
        let mut q = Self::default_profile();
        q.depth = 1;
        q.reliability = Reliability::BestEffort;
        q
    }

    fn yaml_into(&self, out: &mut String, indent: usize) {
        let pad = " ".repeat(indent);
        let history = match self.history {
            History::KeepLast => "keep_last",
            History::KeepAll => "keep_all",
        };
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        };
        let inner = format!("{pad}  ");
        let dur =
            |d: QosDuration, pad: &str| format!("\n{pad}  sec: {}\n{pad}  nsec: {}", d.sec, d.nsec);
        let _ = write!(
            out,
            "{pad}- history: {history}\n{pad}  depth: {}\n{pad}  reliability: {reliability}\n{pad}  durability: {durability}\n{pad}  deadline:{}\n{pad}  lifespan:{}\n{pad}  liveliness: automatic\n{pad}  liveliness_lease_duration:{}\n{pad}  avoid_ros_namespace_conventions: {}\n",
            self.depth,
            dur(self.deadline, inner.as_str()),
            dur(self.lifespan, inner.as_str()),
            dur(self.liveliness_lease_duration, inner.as_str()),
            self.avoid_ros_namespace_conventions
        );
    }
}

impl Default for Qos {
    fn default() -> Self {
        Self::default_profile()
    }
}

/// The YAML list of QoS profiles rosbag2 stores (version 9 form).
fn qos_yaml(profiles: &[Qos], indent: usize) -> String {
    let mut s = String::new();
    for q in profiles {
        q.yaml_into(&mut s, indent);
    }
    if s.is_empty() {
        s.push_str(&" ".repeat(indent));
        s.push_str("[]\n");
    }
    s
}

/// Chunk compression of the MCAP file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BagCompression {
    /// No compression (rosbag2's default MCAP preset).
    #[default]
    None,
    /// zstd chunks (rosbag2's `zstd_fast` preset).
    Zstd,
    /// LZ4 chunks.
    Lz4,
}

/// Options of a [`BagWriter`].
#[derive(Clone, Debug)]
pub struct BagOptions {
    /// Chunk compression. Default none.
    pub compression: BagCompression,
    /// Target uncompressed chunk size (bytes), > 0. Default 1 MiB (the mcap
    /// crate's default).
    pub chunk_size: u64,
    /// `ros_distro` written into the metadata. Default `"jazzy"`.
    pub ros_distro: String,
}

impl Default for BagOptions {
    fn default() -> Self {
        BagOptions {
            compression: BagCompression::None,
            chunk_size: mcap::WriteOptions::DEFAULT_CHUNK_SIZE,
            ros_distro: "jazzy".to_string(),
        }
    }
}

/// A typed handle of a topic in one bag, returned by
/// [`BagWriter::add_topic`].
#[derive(Debug)]
pub struct Topic<M> {
    bag_id: u64,
    index: usize,
    _message: PhantomData<fn(&M)>,
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        Topic {
            bag_id: self.bag_id,
            index: self.index,
            _message: PhantomData,
        }
    }
}

struct TopicEntry {
    name: String,
    type_name: &'static str,
    qos: Vec<Qos>,
    type_hash: String,
    channel_id: u16,
    count: u64,
}

/// Checks a fully qualified ROS 2 topic name: `/` then tokens of
/// `[A-Za-z0-9_]` (not starting with a digit, no `__`), separated by `/`.
pub fn is_valid_topic_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('/') else {
        return false;
    };
    !rest.is_empty()
        && !name.contains("__")
        && rest.split('/').all(|tok| {
            !tok.is_empty()
                && !tok.starts_with(|c: char| c.is_ascii_digit())
                && tok.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

/// Writes one ROS 2 bag folder (see the module docs).
pub struct BagWriter {
    id: u64,
    final_dir: PathBuf,
    tmp_dir: PathBuf,
    file_name: String,
    mcap: Option<mcap::Writer<BufWriter<File>>>,
    options: BagOptions,
    topics: Vec<TopicEntry>,
    schemas: BTreeMap<&'static str, u16>,
    first_ns: Option<u64>,
    last_ns: u64,
    sequence: u32,
}

impl BagWriter {
    /// Starts a bag that will appear at `dir` when [`finish`](Self::finish)
    /// is called. `dir` must not exist; its parent must.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, BagError> {
        Self::create_with(dir, BagOptions::default())
    }

    /// [`create`](Self::create) with options.
    pub fn create_with(dir: impl AsRef<Path>, options: BagOptions) -> Result<Self, BagError> {
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() {
            return Err(BagError::Exists(dir));
        }
        let name = dir
            .file_name()
            .ok_or_else(|| BagError::NoName(dir.clone()))?
            .to_string_lossy()
            .into_owned();
        let parent = match dir.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        let tmp_dir = parent.join(format!(".{name}.partial-{}-{id}", std::process::id()));
        std::fs::create_dir(&tmp_dir).map_err(|source| BagError::Io {
            path: tmp_dir.clone(),
            source,
        })?;
        let file_name = format!("{name}_0.mcap");
        let mcap_path = tmp_dir.join(&file_name);
        let result = (|| {
            let file = File::create(&mcap_path).map_err(|source| BagError::Io {
                path: mcap_path.clone(),
                source,
            })?;
            let compression = match options.compression {
                BagCompression::None => None,
                BagCompression::Zstd => Some(mcap::Compression::Zstd),
                BagCompression::Lz4 => Some(mcap::Compression::Lz4),
            };
            mcap::WriteOptions::new()
                .profile("ros2")
                .library(format!("rheograsp {}", env!("CARGO_PKG_VERSION")))
                .compression(compression)
                .chunk_size(Some(options.chunk_size.max(1)))
                .create(BufWriter::new(file))
                .map_err(|source| BagError::Mcap {
                    path: mcap_path.clone(),
                    source,
                })
        })();
        let mcap = match result {
            Ok(w) => w,
            Err(e) => {
                let _ = std::fs::remove_dir_all(&tmp_dir);
                return Err(e);
            }
        };
        Ok(BagWriter {
            id,
            final_dir: dir,
            tmp_dir,
            file_name,
            mcap: Some(mcap),
            options,
            topics: Vec::new(),
            schemas: BTreeMap::new(),
            first_ns: None,
            last_ns: 0,
            sequence: 0,
        })
    }

    /// The folder the bag will have once finished.
    pub fn path(&self) -> &Path {
        &self.final_dir
    }

    fn mcap_path(&self) -> PathBuf {
        self.tmp_dir.join(&self.file_name)
    }

    fn mcap_err(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.final_dir.join(&self.file_name),
            source,
        }
    }

    /// Adds a topic of message type `M` offered with `qos`. Adding the same
    /// name twice with the same type returns the same topic; with another
    /// type it is an error.
    pub fn add_topic<M: RosMessage>(&mut self, name: &str, qos: Qos) -> Result<Topic<M>, BagError> {
        if !is_valid_topic_name(name) {
            return Err(BagError::TopicName(name.to_string()));
        }
        if let Some(index) = self.topics.iter().position(|t| t.name == name) {
            let t = &self.topics[index];
            if t.type_name != M::TYPE_NAME {
                return Err(BagError::DuplicateTopic {
                    name: name.to_string(),
                    first: t.type_name.to_string(),
                    second: M::TYPE_NAME.to_string(),
                });
            }
            return Ok(Topic {
                bag_id: self.id,
                index,
                _message: PhantomData,
            });
        }
        let schema_id = match self.schemas.get(M::TYPE_NAME) {
            Some(&id) => id,
            None => {
                let def = M::definition();
                let r = self
                    .mcap
                    .as_mut()
                    .expect("writer open until finish")
                    .add_schema(M::TYPE_NAME, "ros2msg", def.as_bytes());
                let id = r.map_err(|e| self.mcap_err(e))?;
                self.schemas.insert(M::TYPE_NAME, id);
                id
            }
        };
        let qos = vec![qos];
        let mut meta = BTreeMap::new();
        meta.insert(
            "offered_qos_profiles".to_string(),
            qos_yaml(&qos, 0).trim_end().to_string(),
        );
        let type_hash = M::type_hash();
        meta.insert("topic_type_hash".to_string(), type_hash.clone());
        let r = self
            .mcap
            .as_mut()
            .expect("writer open until finish")
            .add_channel(schema_id, name, "cdr", &meta);
        let channel_id = r.map_err(|e| self.mcap_err(e))?;
        self.topics.push(TopicEntry {
            name: name.to_string(),
            type_name: M::TYPE_NAME,
            qos,
            type_hash,
            channel_id,
            count: 0,
        });
        Ok(Topic {
            bag_id: self.id,
            index: self.topics.len() - 1,
            _message: PhantomData,
        })
    }

    /// Writes `msg` on `topic` at `stamp_ns` (ns, the bag's receive and
    /// publish time; use the message's header stamp).
    pub fn write<M: RosMessage>(
        &mut self,
        topic: &Topic<M>,
        stamp_ns: u64,
        msg: &M,
    ) -> Result<(), BagError> {
        if topic.bag_id != self.id {
            return Err(BagError::ForeignTopic(format!("#{}", topic.index)));
        }
        let entry = &self.topics[topic.index];
        let data = encode_cdr(msg).map_err(|source| BagError::Cdr {
            topic: entry.name.clone(),
            source,
        })?;
        let header = mcap::records::MessageHeader {
            channel_id: entry.channel_id,
            sequence: self.sequence,
            log_time: stamp_ns,
            publish_time: stamp_ns,
        };
        let r = self
            .mcap
            .as_mut()
            .expect("writer open until finish")
            .write_to_known_channel(&header, &data);
        r.map_err(|e| self.mcap_err(e))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.topics[topic.index].count += 1;
        self.first_ns = Some(self.first_ns.map_or(stamp_ns, |f| f.min(stamp_ns)));
        self.last_ns = self.last_ns.max(stamp_ns);
        Ok(())
    }

    /// Number of messages written so far.
    pub fn message_count(&self) -> u64 {
        self.topics.iter().map(|t| t.count).sum()
    }

    /// rosbag2's BagMetadata (version 9) as YAML, `indent` spaces deep.
    fn metadata_yaml(&self, indent: usize) -> String {
        let p = " ".repeat(indent);
        let start = self.first_ns.unwrap_or(0);
        let duration = self.first_ns.map_or(0, |f| self.last_ns - f);
        let count = self.message_count();
        let (format, mode) = ("", "");
        let mut s = String::new();
        let _ = writeln!(s, "{p}version: 9");
        let _ = writeln!(s, "{p}storage_identifier: mcap");
        let _ = writeln!(s, "{p}duration:\n{p}  nanoseconds: {duration}");
        let _ = writeln!(
            s,
            "{p}starting_time:\n{p}  nanoseconds_since_epoch: {start}"
        );
        let _ = writeln!(s, "{p}message_count: {count}");
        if self.topics.is_empty() {
            let _ = writeln!(s, "{p}topics_with_message_count: []");
        } else {
            let _ = writeln!(s, "{p}topics_with_message_count:");
        }
        for t in &self.topics {
            let _ = writeln!(s, "{p}  - topic_metadata:");
            let _ = writeln!(s, "{p}      name: {}", yaml_str(&t.name));
            let _ = writeln!(s, "{p}      type: {}", yaml_str(t.type_name));
            let _ = writeln!(s, "{p}      serialization_format: cdr");
            let _ = writeln!(s, "{p}      offered_qos_profiles:");
            s.push_str(&qos_yaml(&t.qos, indent + 8));
            let _ = writeln!(
                s,
                "{p}      type_description_hash: {}",
                yaml_str(&t.type_hash)
            );
            let _ = writeln!(s, "{p}    message_count: {}", t.count);
        }
        let _ = writeln!(s, "{p}compression_format: {}", yaml_str(format));
        let _ = writeln!(s, "{p}compression_mode: {}", yaml_str(mode));
        let _ = writeln!(
            s,
            "{p}relative_file_paths:\n{p}  - {}",
            yaml_str(&self.file_name)
        );
        let _ = writeln!(s, "{p}files:\n{p}  - path: {}", yaml_str(&self.file_name));
        let _ = writeln!(
            s,
            "{p}    starting_time:\n{p}      nanoseconds_since_epoch: {start}"
        );
        let _ = writeln!(s, "{p}    duration:\n{p}      nanoseconds: {duration}");
        let _ = writeln!(s, "{p}    message_count: {count}");
        let _ = writeln!(s, "{p}custom_data: {{}}");
        let _ = writeln!(s, "{p}ros_distro: {}", yaml_str(&self.options.ros_distro));
        s
    }

    /// Finishes the MCAP file (summary, indexes), writes `metadata.yaml` and
    /// moves the folder into place. Returns the bag's folder.
    pub fn finish(mut self) -> Result<PathBuf, BagError> {
        let mut meta = BTreeMap::new();
        meta.insert("serialized_metadata".to_string(), self.metadata_yaml(0));
        meta.insert("ROS_DISTRO".to_string(), self.options.ros_distro.clone());
        let mut writer = self.mcap.take().expect("finish is called once");
        let finished = writer
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".to_string(),
                metadata: meta,
            })
            .and_then(|_| writer.finish().map(|_| ()));
        finished.map_err(|e| self.mcap_err(e))?;
        let file = writer.into_inner().into_inner().map_err(|e| BagError::Io {
            path: self.mcap_path(),
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| BagError::Io {
            path: self.mcap_path(),
            source,
        })?;
        drop(file);
        let yaml = format!("rosbag2_bagfile_information:\n{}", self.metadata_yaml(2));
        let meta_path = self.tmp_dir.join("metadata.yaml");
        std::fs::write(&meta_path, yaml).map_err(|source| BagError::Io {
            path: meta_path.clone(),
            source,
        })?;
        if self.final_dir.exists() {
            return Err(BagError::Exists(self.final_dir.clone()));
        }
        std::fs::rename(&self.tmp_dir, &self.final_dir).map_err(|source| BagError::Io {
            path: self.final_dir.clone(),
            source,
        })?;
        Ok(self.final_dir.clone())
    }
}

impl Drop for BagWriter {
    fn drop(&mut self) {
        // Unfinished (or failed) bags leave nothing behind.
        if self.tmp_dir.exists() {
            let _ = std::fs::remove_dir_all(&self.tmp_dir);
        }
    }
}

/// A YAML scalar: plain when unambiguous, else double quoted (JSON escapes
/// are valid YAML double-quoted escapes).
fn yaml_str(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-'))
        && !s.starts_with(['-', '.'])
        && !matches!(
            s.to_ascii_lowercase().as_str(),
            "true" | "false" | "null" | "yes" | "no" | "on" | "off" | "~"
        )
        && s.parse::<f64>().is_err();
    if plain {
        s.to_string()
    } else {
        serde_json::to_string(s).expect("strings serialize")
    }
}
