//! Discovery: the publish-subscribe services that exist in a deployment, as iceoryx2 lists
//! them (name, payload type, QoS). Used by the recorder (which records what it finds) and by
//! `cairn topics`.

use iceoryx2::prelude::*;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern;

/// A publish-subscribe service as found in the deployment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiscoveredService {
    /// Service name.
    pub name: String,
    /// Payload type name.
    pub type_name: String,
    /// History a late subscriber receives.
    pub history: usize,
    /// Deepest queue a subscriber may ask for.
    pub max_buffer: usize,
}

/// Listing the deployment's services failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cannot list the services of the deployment: {source}")]
pub struct ServicesListError {
    /// iceoryx2's reason.
    pub source: iceoryx2::service::ServiceListError,
}

/// Every publish-subscribe service of the deployment whose `config` is given.
pub fn list_services(config: &iceoryx2::config::Config) -> Result<Vec<DiscoveredService>, ServicesListError> {
    let mut out = Vec::new();
    ipc::Service::list(config, |details| {
        let s = &details.static_details;
        if let MessagingPattern::PublishSubscribe(ps) = s.messaging_pattern() {
            out.push(DiscoveredService {
                name: s.name().as_str().to_string(),
                type_name: ps.message_type_details().payload.type_name().to_string(),
                history: ps.history_size(),
                max_buffer: ps.subscriber_max_buffer_size(),
            });
        }
        CallbackProgression::Continue
    })
    .map_err(|source| ServicesListError { source })?;
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

