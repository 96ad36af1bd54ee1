//! # cairn-runtime: what every Cairn process is built on
//!
//! A [`Runtime`] is one process's membership of a deployment: an iceoryx2 node whose config keeps
//! the deployment's shared memory apart ([`Deployment`]), and the writer id stamped on every sample
//! it publishes. From it come typed [`Publisher`]s and [`Subscriber`]s for the channels of
//! `shared_types::channels`, each paired with an event service so readers block instead of
//! spinning. Around that: the absolute-clock [`PeriodicTimer`], [`TickStats`], real-time setup
//! ([`rt`]), TOML config loading ([`config`]), and the process shell ([`process`]: logging,
//! SIGTERM/SIGINT, systemd).
//!
//! This crate owns no algorithm and no channel name.
#![warn(missing_docs)]

pub mod channel;
pub mod clock;
pub mod config;
pub mod deployment;
pub mod discovery;
pub mod erased;
pub mod process;
pub mod rt;
pub mod stats;

pub use channel::{ChannelCheckError, PortCountError, PublishError, Publisher, PublisherOpenError, ReceiveStats, Received, SampleTypeMismatch, ServiceOpenError, Subscriber, SubscriberOpenError, Wake};
pub use clock::{monotonic_ns, PeriodicTimer, Tick};
pub use deployment::{Deployment, DeploymentNameError};
pub use erased::{AnySubscriber, AnySubscriberOpenError};
pub use stats::{Percentiles, TickStats, TickSummary};

pub use iceoryx2;

use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::*;
use process::{ClassifyExit, ExitClass};
use shared_types::{Channel, ChannelSpec, Sample};

/// Creating a [`Runtime`] failed.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeInitError {
    /// The deployment name is unusable.
    #[error(transparent)]
    Deployment(#[from] DeploymentNameError),
    /// The node name is unusable.
    #[error("node name `{name}` is invalid: {source}")]
    NodeName {
        /// Node name.
        name: String,
        /// iceoryx2's reason.
        source: SemanticStringError,
    },
    /// iceoryx2 refused to create the node.
    #[error("cannot create the iceoryx2 node `{name}`: {source}")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2's reason.
        source: NodeCreationFailure,
    },
}

impl ClassifyExit for RuntimeInitError {
    fn exit_class(&self) -> ExitClass {
        match self {
            // Both names come from the configuration (`CAIRN_DEPLOYMENT`, the launch file).
            Self::Deployment(_) | Self::NodeName { .. } => ExitClass::Config,
            Self::Node { .. } => ExitClass::Runtime,
        }
    }
}

/// One process's membership of a deployment.
pub struct Runtime {
    deployment: Deployment,
    node: Node<ipc::Service>,
    writer_id: u64,
}

impl Runtime {
    /// Joins the deployment named by `CAIRN_DEPLOYMENT` as node `name`.
    pub fn from_env(name: &str) -> Result<Self, RuntimeInitError> {
        Self::new(Deployment::from_env()?, name)
    }

    /// Joins `deployment` as node `name`.
    pub fn new(deployment: Deployment, name: &str) -> Result<Self, RuntimeInitError> {
        let node_name = NodeName::new(name).map_err(|source| RuntimeInitError::NodeName { name: name.to_string(), source })?;
        // Signals are ours to handle (`process::Shutdown`); an explicit config means iceoryx2
        // never searches for, nor warns about, a config file.
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(deployment.config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|source| RuntimeInitError::Node { name: name.to_string(), source })?;
        let writer_id = writer_id_for(std::process::id(), monotonic_ns());
        Ok(Self { deployment, node, writer_id })
    }

    /// The deployment joined.
    pub fn deployment(&self) -> &Deployment {
        &self.deployment
    }

    /// The iceoryx2 node, for what the helpers do not cover (discovery, WaitSets).
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The id stamped as `writer_id` on every sample this process publishes.
    pub fn writer_id(&self) -> u64 {
        self.writer_id
    }

    /// A publisher on `channel`.
    pub fn publisher<T: Sample>(&self, channel: &Channel<T>) -> Result<Publisher<T>, PublisherOpenError> {
        Publisher::open(&self.node, channel.spec, self.writer_id)
    }

    /// A subscriber on `channel` with the registry's queue depth, woken on every publish.
    pub fn subscriber<T: Sample>(&self, channel: &Channel<T>) -> Result<Subscriber<T>, SubscriberOpenError> {
        Subscriber::open(&self.node, channel.spec, channel.spec.buffer, Wake::OnPublish)
    }

    /// A subscriber on `channel` queueing at most `buffer` samples (1 for latest-value readers),
    /// woken as `wake` says.
    pub fn subscriber_with<T: Sample>(&self, channel: &Channel<T>, buffer: usize, wake: Wake) -> Result<Subscriber<T>, SubscriberOpenError> {
        Subscriber::open(&self.node, channel.spec, buffer, wake)
    }

    /// A subscriber for a channel known only at run time (discovered by the recorder or named on
    /// the command line), after dispatching on its type with `shared_types::visit_type`. Refused
    /// when `T` is not the type `spec` carries.
    pub fn subscriber_for_spec<T: Sample>(&self, spec: ChannelSpec, buffer: usize) -> Result<Subscriber<T>, SubscriberOpenError> {
        Subscriber::open(&self.node, spec, buffer, Wake::OnPublish)
    }

    /// A publisher for a channel known only at run time (`cairn bench`, tools); as
    /// [`subscriber_for_spec`](Self::subscriber_for_spec).
    pub fn publisher_for_spec<T: Sample>(&self, spec: ChannelSpec) -> Result<Publisher<T>, PublisherOpenError> {
        Publisher::open(&self.node, spec, self.writer_id)
    }

    /// The raw iceoryx2 publish-subscribe service of `spec`, opened (or created) with the
    /// registry's QoS, for what must bypass the helpers: fault-injection tests that put samples
    /// validation would refuse on a channel, and tools. Refused when `T` is not the channel's type.
    pub fn pubsub_service<T: Sample>(
        &self,
        spec: &ChannelSpec,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>, ServiceOpenError> {
        channel::open_pubsub::<T>(&self.node, spec).map(|(_, service)| service)
    }

    /// Publishers and subscribers connected to the existing channel `spec` (never creates it).
    pub fn port_counts<T: Sample>(&self, spec: &ChannelSpec) -> Result<(usize, usize), PortCountError> {
        channel::port_counts::<T>(&self.node, spec)
    }

    /// Removes the shared-memory resources of dead nodes of this deployment; returns how many
    /// dead nodes were found and how many were cleaned.
    pub fn clean_dead_nodes(&self) -> (usize, usize) {
        let mut found = 0;
        let mut cleaned = 0;
        let _ = Node::<ipc::Service>::list(self.deployment.config(), |state| {
            if let NodeState::Dead(view) = state {
                found += 1;
                if view.try_remove_stale_resources().is_ok() {
                    cleaned += 1;
                }
            }
            CallbackProgression::Continue
        });
        (found, cleaned)
    }
}

/// A writer id from a pid and a start time: distinct for every process instance (so readers see
/// a restart as a new writer), never 0. The pid is its upper 32 bits ([`writer_pid`]), so a
/// reader can tell which process of the supervisor's table wrote a sample (the controller
/// executes only the active planner's plans); the lower 32 bits hash the start time.
pub fn writer_id_for(pid: u32, start_ns: u64) -> u64 {
    // splitmix64 finaliser: cheap and well mixed.
    let mut z = start_ns ^ 0x9E37_79B9_7F4A_7C15;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    let low = ((z ^ (z >> 31)) & 0xFFFF_FFFF).max(1);
    (u64::from(pid) << 32) | low
}

/// The pid of the process instance that has writer id `writer_id` ([`writer_id_for`]).
pub fn writer_pid(writer_id: u64) -> u32 {
    (writer_id >> 32) as u32
}
