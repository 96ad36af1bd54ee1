//! Every file a deployment's process creates lies under the deployment's own directories:
//! `/tmp/cairn/NAME/` and `/dev/shm/cairn_NAME_*`, none elsewhere.
//!
//! The only test of its binary, so that every file this process holds open or mapped is this
//! deployment's (tests of one binary share a process, and their deployments would mix).

use std::path::{Path, PathBuf};

use cairn_runtime::{Deployment, Runtime};
use shared_types::channels::PULSE_FAST;

/// Every file of the file system this process has mapped (`/proc/self/maps`) or open
/// (`/proc/self/fd`) in `/tmp` or `/dev/shm`: where iceoryx2 keeps what it creates.
fn files_held_in_tmp_and_shm() -> Vec<PathBuf> {
    let maps = std::fs::read_to_string("/proc/self/maps").expect("/proc/self/maps");
    // The path is the sixth column; the kernel appends " (deleted)" to unlinked files.
    let mapped = maps.lines().filter_map(|l| l.split_whitespace().nth(5)).map(PathBuf::from);
    let open = std::fs::read_dir("/proc/self/fd").expect("/proc/self/fd").flatten().filter_map(|e| std::fs::read_link(e.path()).ok());
    let mut held: Vec<PathBuf> = mapped.chain(open).filter(|p| p.starts_with("/tmp") || p.starts_with("/dev/shm")).collect();
    held.sort();
    held.dedup();
    held
}

fn is_under(d: &Deployment, p: &Path) -> bool {
    let in_shm = p.parent() == Some(Path::new("/dev/shm")) && p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(&d.shm_prefix()));
    in_shm || p.starts_with(d.root_dir())
}

#[test]
fn every_file_a_deployment_creates_is_under_its_own_directories_and_none_is_left() {
    let d = Deployment::new(&format!("rt-files-{}", std::process::id())).unwrap();
    d.remove_all_files().unwrap();
    // Held before the deployment is joined (a log file the test's output goes to): not its.
    let before = files_held_in_tmp_and_shm();
    {
        let rt = Runtime::new(d.clone(), "lister").unwrap();
        // A publisher and a woken subscriber: both services, every port kind.
        let _p = rt.publisher(&PULSE_FAST).unwrap();
        let _s = rt.subscriber(&PULSE_FAST).unwrap();
        let mut held = files_held_in_tmp_and_shm();
        held.retain(|p| !before.contains(p));
        assert!(held.iter().any(|p| p.starts_with("/dev/shm")), "no shared-memory segment mapped: {held:?}");
        let elsewhere: Vec<&PathBuf> = held.iter().filter(|p| !is_under(&d, p)).collect();
        assert!(elsewhere.is_empty(), "files outside {}/ and /dev/shm/{}*: {elsewhere:?}", d.root_dir(), d.shm_prefix());
        let listed = d.leftover_files();
        let unlisted: Vec<&PathBuf> = held.iter().filter(|p| !p.to_string_lossy().ends_with(".global_mgmt") && !listed.contains(p)).collect();
        assert!(unlisted.is_empty(), "held but not found by leftover_files(): {unlisted:?}");
    }
    // Dropping every port and the node removes what they created.
    let left = d.leftover_files();
    d.remove_all_files().unwrap();
    assert!(left.is_empty(), "left behind after a clean exit: {left:?}");
}
