//! Planner side, in Rust: subscribe to the state, send commands.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use super::config::{ShmConfig, ShmError};
use super::layout::{CommandSample, StateSample};
use super::node::{create_node, service_err, service_name};

/// Retries `open` until it succeeds or `timeout` passes (the node may start later).
fn open_retrying<T, E: core::fmt::Debug>(
    timeout: Duration,
    service: &str,
    mut open: impl FnMut() -> Result<T, E>,
) -> Result<T, ShmError> {
    let start = Instant::now();
    loop {
        match open() {
            Ok(t) => return Ok(t),
            Err(e) if start.elapsed() >= timeout => {
                return Err(service_err(service, "open (is the node running?)", e))
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
}

/// Receives [`StateSample`]s zero-copy and waits on `<prefix>/state/event`.
pub struct StateSubscriber {
    subscriber: Subscriber<ipc::Service, StateSample, ()>,
    listener: Listener<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl StateSubscriber {
    /// Opens the node's services (waiting up to `timeout` for them to exist);
    /// `buffer` samples are queued for this subscriber (≤ the node's `state_buffer`).
    pub fn open(
        config: &ShmConfig,
        node_name: &str,
        buffer: usize,
        timeout: Duration,
    ) -> Result<Self, ShmError> {
        config.validate()?;
        let state = config.state_service();
        let event = config.state_event_service();
        let node = create_node(node_name, &state)?;
        let state_name = service_name(&state)?;
        let event_name = service_name(&event)?;
        let pubsub = open_retrying(timeout, &state, || {
            node.service_builder(&state_name)
                .publish_subscribe::<StateSample>()
                .open()
        })?;
        let subscriber = pubsub
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| service_err(&state, "create subscriber", e))?;
        let ev = open_retrying(timeout, &event, || {
            node.service_builder(&event_name).event().open()
        })?;
        let listener = ev
            .listener_builder()
            .create()
            .map_err(|e| service_err(&event, "create listener", e))?;
        Ok(Self {
            subscriber,
            listener,
            _node: node,
        })
    }

    /// The next queued sample, if any (a view into shared memory).
    pub fn try_recv(&self) -> Result<Option<Sample<ipc::Service, StateSample, ()>>, ShmError> {
        self.subscriber
            .receive()
            .map_err(|e| service_err("state", "receive", e))
    }

    /// Blocks until the state event fires or `timeout` passes; returns the
    /// number of notifications.
    pub fn wait_event(&self, timeout: Duration) -> Result<u64, ShmError> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| service_err("state/event", "wait", e))
    }
}

/// Sends [`CommandSample`]s to `<prefix>/command`.
pub struct CommandPublisher {
    publisher: Publisher<ipc::Service, CommandSample, ()>,
    _node: Node<ipc::Service>,
    service: String,
}

impl CommandPublisher {
    /// Opens the node's command service (waiting up to `timeout` for it).
    pub fn open(config: &ShmConfig, node_name: &str, timeout: Duration) -> Result<Self, ShmError> {
        config.validate()?;
        let service = config.command_service();
        let node = create_node(node_name, &service)?;
        let name = service_name(&service)?;
        let pubsub = open_retrying(timeout, &service, || {
            node.service_builder(&name)
                .publish_subscribe::<CommandSample>()
                .open()
        })?;
        let publisher = pubsub
            .publisher_builder()
            .create()
            .map_err(|e| service_err(&service, "create publisher", e))?;
        Ok(Self {
            publisher,
            _node: node,
            service,
        })
    }

    /// Sends a copy of `command` (536 bytes); returns the number of receivers.
    pub fn send(&self, command: &CommandSample) -> Result<usize, ShmError> {
        self.publisher
            .send_copy(*command)
            .map_err(|e| service_err(&self.service, "send", e))
    }
}
