//! iceoryx2 node creation and cleanup of what killed processes left behind.

use iceoryx2::prelude::*;

use super::config::ShmError;

/// What [`cleanup_dead_nodes`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead iceoryx2 nodes whose shared memory and service registrations were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be cleaned (another process is cleaning them,
    /// or this process lacks the permission).
    pub failed: u64,
}

/// Creates an iceoryx2 IPC node named `name`, with signal handling left to the
/// application (the node's tokio runtime handles Ctrl-C, not iceoryx2).
pub(crate) fn create_node(name: &str, service: &str) -> Result<Node<ipc::Service>, ShmError> {
    let node_name = NodeName::new(name).map_err(|e| ShmError::Config {
        field: "node_name",
        expected: format!("a valid iceoryx2 node name, got {name:?} ({e:?})"),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ShmError::Service {
            service: service.to_string(),
            what: "create iceoryx2 node",
            detail: format!("{e:?}"),
        })
}

/// Parses a full service name.
pub(crate) fn service_name(name: &str) -> Result<ServiceName, ShmError> {
    ServiceName::new(name).map_err(|e| ShmError::Config {
        field: "prefix",
        expected: format!(
            "a prefix that makes a valid iceoryx2 service name, got {name:?} ({e:?})"
        ),
    })
}

/// Removes the resources of every dead iceoryx2 node on this host (its
/// shared-memory segments, and its ports in the services it had opened), so a
/// node restarted after `kill -9` can create its services again. A service
/// whose last owner was dead is removed with it.
pub fn cleanup_dead_nodes(node: &Node<ipc::Service>) -> CleanupReport {
    let s = node.try_cleanup_dead_nodes();
    CleanupReport {
        cleaned: s.cleanups,
        failed: s.failed_cleanups,
    }
}

pub(crate) fn service_err(service: &str, what: &'static str, e: impl core::fmt::Debug) -> ShmError {
    ShmError::Service {
        service: service.to_string(),
        what,
        detail: format!("{e:?}"),
    }
}
