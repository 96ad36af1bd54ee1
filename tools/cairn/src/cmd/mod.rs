//! One module per subcommand, plus what several share.

pub mod bench;
pub mod check_urdf;
pub mod courses;
pub mod demo;
pub mod dyn_cmd;
pub mod echo;
pub mod faults;
pub mod hz;
pub mod info;
pub mod plan;
pub mod plan_draw;
pub mod plot;
pub mod record;
pub mod replay;
pub mod report;
pub mod request;
pub mod segment;
pub mod sim;
pub mod status;
pub mod topics;
pub mod trial;
pub mod up;

use anyhow::Context;
use cairn_runtime::{Deployment, Runtime};

/// The supervisor of the deployment did not answer in time: a failure of the run (exit 1), not
/// of the arguments.
#[derive(Debug)]
pub enum SupervisorSilentError {
    /// No health sample arrived.
    NoHealth {
        /// The deployment asked.
        deployment: String,
        /// How long `cairn` waited, s.
        timeout_s: f64,
    },
    /// No supervisor subscribes to requests.
    NotListening {
        /// The deployment asked.
        deployment: String,
    },
    /// The supervisor did not reply to a request.
    NoReply {
        /// How long `cairn` waited, s.
        timeout_s: f64,
    },
}

impl std::fmt::Display for SupervisorSilentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoHealth { deployment, timeout_s } => write!(f, "no health sample from a supervisor in deployment `{deployment}` within {timeout_s} s: is it running (`cairn up`)?"),
            Self::NotListening { deployment } => write!(f, "no supervisor listens in deployment `{deployment}` (is `cairn up` running?)"),
            Self::NoReply { timeout_s } => write!(f, "no reply from the supervisor within {timeout_s} s"),
        }
    }
}

impl std::error::Error for SupervisorSilentError {}

/// The deployment named by `--deployment`, `CAIRN_DEPLOYMENT` or the default.
pub fn deployment(name: Option<&str>) -> anyhow::Result<Deployment> {
    Ok(match name {
        Some(n) => Deployment::new(n)?,
        None => Deployment::from_env()?,
    })
}

/// Joins the deployment as a short-lived CLI node.
pub fn join(name: Option<&str>, role: &str) -> anyhow::Result<Runtime> {
    let d = deployment(name)?;
    let node = format!("cairn-{role}-{}", std::process::id());
    Runtime::new(d, &node).context("joining the deployment")
}

/// The registry entry of `name`, or an error listing the known channels.
pub fn channel(name: &str) -> anyhow::Result<&'static shared_types::ChannelSpec> {
    shared_types::channels::find(name).ok_or_else(|| {
        let known: Vec<&str> = shared_types::channels::ALL.iter().map(|c| c.name).collect();
        anyhow::anyhow!("`{name}` is not a registered channel; known: {}", known.join(", "))
    })
}
