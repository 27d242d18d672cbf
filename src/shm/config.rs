//! Names and quality of service of the shared-memory services.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of the shared-memory channel.
#[derive(Debug, Error)]
pub enum ShmError {
    /// A configuration field is out of range.
    #[error("shm config: field `{field}`: {expected}")]
    Config {
        /// Field name.
        field: &'static str,
        /// What was expected.
        expected: String,
    },
    /// iceoryx2 failed while setting up or using a service.
    #[error("iceoryx2 service `{service}`: {what}: {detail}")]
    Service {
        /// Full service name.
        service: String,
        /// Operation that failed.
        what: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// The state filled in by the caller is inconsistent (nothing was sent).
    #[error("state sample not sent: {0}")]
    InvalidState(String),
}

/// Where the shared-memory services live and how much they buffer.
///
/// QoS rationale: the physics thread must never block on a planner. Both
/// services are created with iceoryx2's *safe overflow*: when a subscriber's
/// queue is full, the publisher overwrites that subscriber's oldest sample,
/// so a slow subscriber loses old samples and the publisher never waits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShmConfig {
    /// Prefix of every service name, for namespacing several nodes on one
    /// host: `<prefix>/state`, `<prefix>/state/event`, `<prefix>/command`.
    /// Default `"rheograsp"`. Non-empty, no leading or trailing `/`, at most
    /// 200 characters.
    pub prefix: String,
    /// iceoryx2 node name (shown by `iox2 node list`). Default `"rheograsp"`.
    pub node_name: String,
    /// Samples each state subscriber may queue before its oldest is
    /// overwritten (samples; at 1 kHz, 64 = 64 ms of slack). Range 1..=4096,
    /// default 64.
    pub state_buffer: usize,
    /// Latest state samples a late subscriber receives on connection
    /// (samples). Range 0..=state_buffer, default 1.
    pub state_history: usize,
    /// State subscribers served at once. Range 1..=64, default 8. Shared
    /// memory: about `(state_buffer · state_subscribers + state_history + 2) ·
    /// 214,616` bytes (110 MB for the defaults, allocated lazily by the kernel).
    pub state_subscribers: usize,
    /// Event listeners on `<prefix>/state/event` served at once. Range 1..=64, default 16.
    pub event_listeners: usize,
    /// Commands queued between two physics steps before the oldest is
    /// overwritten (samples). Range 1..=4096, default 64.
    pub command_buffer: usize,
    /// Command publishers (planners) connected at once. Range 1..=64, default 8.
    pub command_publishers: usize,
    /// Remove the shared memory of dead iceoryx2 nodes (a killed rheograsp or
    /// planner) before creating the services. Default true.
    pub cleanup_dead_nodes: bool,
}

impl Default for ShmConfig {
    fn default() -> Self {
        Self {
            prefix: "rheograsp".into(),
            node_name: "rheograsp".into(),
            state_buffer: 64,
            state_history: 1,
            state_subscribers: 8,
            event_listeners: 16,
            command_buffer: 64,
            command_publishers: 8,
            cleanup_dead_nodes: true,
        }
    }
}

impl ShmConfig {
    /// `<prefix>/state`.
    pub fn state_service(&self) -> String {
        format!("{}/state", self.prefix)
    }

    /// `<prefix>/state/event`.
    pub fn state_event_service(&self) -> String {
        format!("{}/state/event", self.prefix)
    }

    /// `<prefix>/command`.
    pub fn command_service(&self) -> String {
        format!("{}/command", self.prefix)
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), ShmError> {
        let bad = |field, expected: &str| {
            Err(ShmError::Config {
                field,
                expected: expected.to_string(),
            })
        };
        let p = &self.prefix;
        if p.is_empty() || p.len() > 200 || p.starts_with('/') || p.ends_with('/') {
            return bad(
                "prefix",
                &format!(
                    "non-empty, at most 200 characters, no leading or trailing '/', got {p:?}"
                ),
            );
        }
        if p.chars().any(|c| c.is_control() || c == '\0') || p.contains("//") {
            return bad(
                "prefix",
                &format!("printable, no empty path segment, got {p:?}"),
            );
        }
        let n = &self.node_name;
        if n.is_empty() || n.len() > 128 || n.chars().any(|c| c.is_control()) {
            return bad(
                "node_name",
                &format!("1 to 128 printable characters, got {n:?}"),
            );
        }
        let ranges: [(&'static str, usize, usize, usize); 5] = [
            ("state_buffer", self.state_buffer, 1, 4096),
            ("state_subscribers", self.state_subscribers, 1, 64),
            ("event_listeners", self.event_listeners, 1, 64),
            ("command_buffer", self.command_buffer, 1, 4096),
            ("command_publishers", self.command_publishers, 1, 64),
        ];
        for (field, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return bad(field, &format!("in {lo}..={hi}, got {v}"));
            }
        }
        if self.state_history > self.state_buffer {
            return bad(
                "state_history",
                &format!(
                    "at most state_buffer ({}), got {}",
                    self.state_buffer, self.state_history
                ),
            );
        }
        Ok(())
    }
}
