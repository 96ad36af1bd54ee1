//! Finding what to record: every publish-subscribe service of the deployment, matched against
//! the channel registry and the sample types this build knows.
//!
//! Listing the services is the runtime's (`cairn_runtime::discovery`, shared with
//! `cairn topics`); [`classify`] is pure and decides, per service, the [`ChannelSpec`] to
//! subscribe with or why the service cannot be recorded.

pub use cairn_runtime::discovery::{list_services, DiscoveredService, ServicesListError};
use shared_types::ChannelSpec;

use crate::format::ChannelSource;

/// What to do with a discovered service.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// Record it, subscribing as `spec` with a queue of `spec.buffer`.
    Record {
        /// The channel as the recorder opens it.
        spec: ChannelSpec,
        /// Whether `spec` is the registry's or built from the service.
        source: ChannelSource,
    },
    /// Its type is not one this build knows, so it has no layout: report, do not record.
    UnknownType,
}

/// Decides how to record `service`. A registry channel is opened with the registry's spec
/// (queue depth sized for its rate); a channel outside the registry whose type is known, with
/// the QoS found on the service and no rate or deadline.
///
/// The subscriber is opened with cairn-runtime's port limits (publishers, subscribers, nodes
/// per service): a service created outside cairn-runtime with smaller limits refuses it, and is
/// then reported as not recorded with iceoryx2's reason.
///
/// The spec of a channel outside the registry holds its name as `&'static str`, as every
/// `ChannelSpec` does: the name is leaked, once per such channel for the life of the process
/// (the caller classifies each service once).
pub fn classify(service: &DiscoveredService) -> Plan {
    if let Some(spec) = shared_types::channels::find(&service.name) {
        if spec.type_name == service.type_name {
            return Plan::Record { spec: *spec, source: ChannelSource::Registry };
        }
    }
    let Some(type_name) = shared_types::all_type_names().into_iter().find(|t| *t == service.type_name) else {
        return Plan::UnknownType;
    };
    let spec = ChannelSpec {
        name: Box::leak(service.name.clone().into_boxed_str()),
        type_name,
        rate_hz: 0.0,
        deadline_ns: 0,
        history: service.history,
        buffer: service.max_buffer.max(1),
        description: "",
    };
    Plan::Record { spec, source: ChannelSource::Discovered }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::channels::PULSE_FAST;

    fn service(name: &str, type_name: &str) -> DiscoveredService {
        DiscoveredService { name: name.to_string(), type_name: type_name.to_string(), history: 2, max_buffer: 32 }
    }

    #[test]
    fn a_registry_channel_is_opened_with_the_registry_spec() {
        let plan = classify(&service("test/pulse_fast", "cairn/Pulse/v1"));
        assert_eq!(plan, Plan::Record { spec: PULSE_FAST.spec, source: ChannelSource::Registry });
    }

    #[test]
    fn a_channel_outside_the_registry_keeps_the_qos_of_its_service() {
        let Plan::Record { spec, source } = classify(&service("lab/extra_pulse", "cairn/Pulse/v1")) else { panic!("not recorded") };
        assert_eq!(source, ChannelSource::Discovered);
        assert_eq!((spec.name, spec.type_name, spec.history, spec.buffer, spec.rate_hz), ("lab/extra_pulse", "cairn/Pulse/v1", 2, 32, 0.0));
    }

    #[test]
    fn a_service_of_an_unknown_type_is_not_recorded() {
        assert_eq!(classify(&service("lab/blob", "someone/Blob/v3")), Plan::UnknownType);
    }
}
