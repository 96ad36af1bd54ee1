//! Deployments: the iceoryx2 configuration that keeps one Cairn deployment's shared memory apart
//! from every other one on the machine (a test, the demo, the robot).
//!
//! A deployment is a name. Its iceoryx2 files live under `/tmp/cairn/<name>/` and its shared
//! memory segments carry the prefix `cairn_<name>_`, so a test can remove everything it created,
//! and a leftover segment says which deployment left it. Every process of a deployment reads the
//! name from `CAIRN_DEPLOYMENT` (the supervisor passes it to its children).

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path};
use iceoryx2::prelude::SemanticString;

/// Environment variable naming the deployment.
pub const DEPLOYMENT_ENV: &str = "CAIRN_DEPLOYMENT";
/// Deployment used when `CAIRN_DEPLOYMENT` is unset.
pub const DEFAULT_DEPLOYMENT: &str = "default";
/// Longest deployment name accepted (iceoryx2 file names are short).
pub const MAX_DEPLOYMENT_NAME: usize = 40;

/// A deployment name was not usable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("deployment name `{name}` is invalid: {reason}")]
pub struct DeploymentNameError {
    /// The name given.
    pub name: String,
    /// Why it was refused.
    pub reason: &'static str,
}

impl crate::process::ClassifyExit for DeploymentNameError {
    fn exit_class(&self) -> crate::process::ExitClass {
        crate::process::ExitClass::Config
    }
}

/// One deployment: a validated name and its iceoryx2 config.
#[derive(Debug, Clone)]
pub struct Deployment {
    name: String,
    config: Config,
}

impl Deployment {
    /// The deployment called `name`: ASCII letters, digits, `-` and `_`, at most
    /// [`MAX_DEPLOYMENT_NAME`] characters.
    pub fn new(name: &str) -> Result<Self, DeploymentNameError> {
        let bad = |reason| DeploymentNameError { name: name.to_string(), reason };
        if name.is_empty() {
            return Err(bad("it is empty"));
        }
        if name.len() > MAX_DEPLOYMENT_NAME {
            return Err(bad("it is longer than 40 characters"));
        }
        if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') {
            return Err(bad("only ASCII letters, digits, '-' and '_' are allowed"));
        }
        let mut config = Config::default();
        let root = format!("{}/", Self::root_dir_of(name));
        let root = Path::new(root.as_bytes()).map_err(|_| bad("it does not form a valid path"))?;
        config.global.set_root_path(&root);
        config.global.prefix = FileName::new(Self::prefix_of(name).as_bytes()).map_err(|_| bad("it does not form a valid file prefix"))?;
        Ok(Self { name: name.to_string(), config })
    }

    /// The deployment named by `CAIRN_DEPLOYMENT`, or [`DEFAULT_DEPLOYMENT`].
    pub fn from_env() -> Result<Self, DeploymentNameError> {
        let name = std::env::var(DEPLOYMENT_ENV).unwrap_or_else(|_| DEFAULT_DEPLOYMENT.to_string());
        Self::new(&name)
    }

    /// The name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 configuration of this deployment.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Directory holding this deployment's iceoryx2 files.
    pub fn root_dir(&self) -> String {
        Self::root_dir_of(&self.name)
    }

    /// Prefix of this deployment's shared-memory segments in `/dev/shm`.
    pub fn shm_prefix(&self) -> String {
        Self::prefix_of(&self.name)
    }

    fn root_dir_of(name: &str) -> String {
        format!("/tmp/cairn/{name}")
    }

    fn prefix_of(name: &str) -> String {
        format!("cairn_{name}_")
    }

    /// Every file of this deployment's nodes and services in the file system: its iceoryx2
    /// directory tree and its shared-memory segments. Empty when every process of the deployment
    /// exited cleanly or had its stale resources removed. Not listed: the one persistent domain
    /// segment (`*.global_mgmt`, a node counter iceoryx2 keeps for the whole deployment by design).
    pub fn leftover_files(&self) -> Vec<std::path::PathBuf> {
        let mut out = self.all_files();
        out.retain(|p| !p.to_string_lossy().ends_with(".global_mgmt"));
        out
    }

    fn all_files(&self) -> Vec<std::path::PathBuf> {
        let mut out = Vec::new();
        fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
            if let Ok(entries) = std::fs::read_dir(dir) {
                for e in entries.flatten() {
                    let p = e.path();
                    if p.is_dir() {
                        walk(&p, out);
                    } else {
                        out.push(p);
                    }
                }
            }
        }
        walk(std::path::Path::new(&self.root_dir()), &mut out);
        let prefix = self.shm_prefix();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    out.push(e.path());
                }
            }
        }
        out
    }

    /// Removes every file of this deployment. Only for when no process of it runs any more
    /// (tests, `cairn clean`): a live process would lose its shared memory.
    pub fn remove_all_files(&self) -> std::io::Result<()> {
        for p in self.all_files() {
            match std::fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        match std::fs::remove_dir_all(self.root_dir()) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deployment_names_are_checked_and_give_separate_roots() {
        let d = Deployment::new("test-1").unwrap();
        assert_eq!(d.root_dir(), "/tmp/cairn/test-1");
        assert_eq!(d.shm_prefix(), "cairn_test-1_");
        assert!(Deployment::new("").is_err());
        assert_eq!(Deployment::new("a/b").unwrap_err().to_string(), "deployment name `a/b` is invalid: only ASCII letters, digits, '-' and '_' are allowed");
        assert!(Deployment::new(&"x".repeat(41)).is_err());
    }
}
