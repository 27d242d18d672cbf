//! Node side of `<prefix>/state` and `<prefix>/state/event`.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;

use super::config::{ShmConfig, ShmError};
use super::layout::{StateSample, MAX_JOINTS, MAX_LINKS, MAX_NODES};
use super::node::{cleanup_dead_nodes, create_node, service_err, service_name, CleanupReport};

/// Publishes one [`StateSample`] per physics step, then notifies the event service.
///
/// Samples are loaned from shared memory, zeroed in place and filled by the
/// caller: the 214,616-byte payload is never built on the stack or copied.
/// Publishing never blocks: a subscriber whose queue is full loses its oldest
/// sample (safe overflow).
pub struct StatePublisher {
    // field order = drop order: ports before their node
    publisher: Publisher<ipc::Service, StateSample, ()>,
    notifier: Notifier<ipc::Service>,
    node: Node<ipc::Service>,
    state_service: String,
    cleanup: CleanupReport,
    published: u64,
}

impl StatePublisher {
    /// Validates `config`, removes resources of dead nodes (if
    /// `config.cleanup_dead_nodes`), and creates or opens both services.
    pub fn new(config: &ShmConfig) -> Result<Self, ShmError> {
        config.validate()?;
        let state_service = config.state_service();
        let event_service = config.state_event_service();
        let node = create_node(&config.node_name, &state_service)?;
        let cleanup = if config.cleanup_dead_nodes {
            cleanup_dead_nodes(&node)
        } else {
            CleanupReport::default()
        };

        let pubsub = node
            .service_builder(&service_name(&state_service)?)
            .publish_subscribe::<StateSample>()
            .enable_safe_overflow(true)
            .history_size(config.state_history)
            .subscriber_max_buffer_size(config.state_buffer)
            .subscriber_max_borrowed_samples(2)
            .max_publishers(1)
            .max_subscribers(config.state_subscribers)
            .max_nodes(config.state_subscribers + 2)
            .open_or_create()
            .map_err(|e| service_err(&state_service, "create or open", e))?;
        let publisher = pubsub
            .publisher_builder()
            .max_loaned_samples(1)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| service_err(&state_service, "create publisher", e))?;

        let event = node
            .service_builder(&service_name(&event_service)?)
            .event()
            .max_notifiers(2)
            .max_listeners(config.event_listeners)
            .max_nodes(config.event_listeners + 2)
            .open_or_create()
            .map_err(|e| service_err(&event_service, "create or open", e))?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| service_err(&event_service, "create notifier", e))?;

        Ok(Self {
            publisher,
            notifier,
            node,
            state_service,
            cleanup,
            published: 0,
        })
    }

    /// Loans a zeroed sample, lets `fill` write it, checks the counts, sends
    /// it, and notifies `<prefix>/state/event`. The caller sets every field
    /// (`stamp_ns`, `seq`, `command_seq`, ...); entries it does not write stay zero.
    pub fn publish<F: FnOnce(&mut StateSample)>(&mut self, fill: F) -> Result<(), ShmError> {
        let mut uninit = self
            .publisher
            .loan_uninit()
            .map_err(|e| service_err(&self.state_service, "loan sample", e))?;
        // SAFETY: every field of StateSample is an integer or a float, for
        // which all-zero bytes are a valid value; the pointer is the loaned,
        // exclusively owned, correctly aligned payload.
        let mut sample = unsafe {
            core::ptr::write_bytes(uninit.payload_mut().as_mut_ptr(), 0, 1);
            uninit.assume_init()
        };
        fill(sample.payload_mut());
        let s = sample.payload();
        if s.n_joints as usize > MAX_JOINTS
            || s.n_links as usize > MAX_LINKS
            || s.n_nodes as usize > MAX_NODES
        {
            return Err(ShmError::InvalidState(format!(
                "n_joints {} (max {MAX_JOINTS}), n_links {} (max {MAX_LINKS}), n_nodes {} (max {MAX_NODES})",
                s.n_joints, s.n_links, s.n_nodes
            )));
        }
        sample
            .send()
            .map_err(|e| service_err(&self.state_service, "send sample", e))?;
        self.published += 1;
        self.notifier
            .notify()
            .map_err(|e| service_err(&self.state_service, "notify event", e))?;
        Ok(())
    }

    /// Samples sent so far.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// What the dead-node cleanup at creation did.
    pub fn cleanup_report(&self) -> CleanupReport {
        self.cleanup
    }

    /// The iceoryx2 node (e.g. to list or clean up nodes).
    pub fn iceoryx2_node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}
