//! The iceoryx2 domain of one stack: its configuration and its removal.
//!
//! Each stack lives in a domain of its own: an iceoryx2 `global.prefix` (`hil_<stack>_`,
//! the start of every file it leaves in /dev/shm) and root path (`/tmp/hil-iox/<stack>/`),
//! both derived from the stack name by [`StackNames`].

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path, SemanticString};

use crate::services::StackNames;

impl StackNames {
    /// The iceoryx2 configuration of this stack: defaults (no config file lookup) with the
    /// stack's own prefix and root path. Every process and every helper of the stack uses it.
    pub fn iceoryx_config(&self) -> Config {
        let mut c = Config::default();
        // The stack name is validated ([A-Za-z0-9_-], <= 48 chars), so both are valid names.
        c.global.prefix = FileName::new(self.iox_prefix().as_bytes())
            .expect("a validated stack name gives a valid iceoryx2 prefix");
        c.global.set_root_path(
            &Path::new(self.iox_root_path().as_bytes())
                .expect("a validated stack name gives a valid iceoryx2 root path"),
        );
        c
    }

    /// Whether `/dev/shm/<file_name>` belongs to this stack's domain. It starts with
    /// [`StackNames::iox_prefix`], and what follows is not another stack's: iceoryx2 names
    /// its files `<prefix><40 hex digits>_…`, so the prefix `hil_rig_` also starts every file
    /// of stack `rig_2` (`hil_rig_2_<hex>_…`), which is told apart by the 40 hex digits that
    /// follow a `_` after a part that could end a stack name. A file under the prefix in any
    /// other form (a leftover planted by hand) counts as this stack's.
    pub fn owns_shm_file(&self, file_name: &str) -> bool {
        file_name
            .strip_prefix(&self.iox_prefix())
            .is_some_and(|rest| !starts_with_other_domain(rest))
    }
}

/// `rest` (what follows a stack's prefix) is `<more of a longer stack name>_<40 hex>[_.]…`.
/// The stack's own files continue with the 40 hex digits at once, then decimal port ids
/// (at most 39 digits) or words: never a second run of 40 hex digits.
fn starts_with_other_domain(rest: &str) -> bool {
    let b = rest.as_bytes();
    let name_char = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'-' || c == b'@';
    (1..b.len()).any(|i| {
        b[i - 1] == b'_'
            && i >= 2
            && b[..i - 1].iter().all(|&c| name_char(c))
            && b.len() > i + 40
            && b[i..i + 40].iter().all(u8::is_ascii_hexdigit)
            && matches!(b[i + 40], b'_' | b'.')
    })
}

/// Remove a stack's whole iceoryx2 domain: every `/dev/shm/<prefix>*` file and its root
/// path. Call it once every node of the stack is gone (a running stack loses its
/// services; [`remove_domain_if_idle`] checks). Nothing to remove is fine; returns what
/// could not be removed, with the OS error (e.g. a file another user left in `/dev/shm`).
pub fn remove_domain(names: &StackNames) -> Vec<(std::path::PathBuf, std::io::Error)> {
    let mut failed = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if names.owns_shm_file(&e.file_name().to_string_lossy())
                && let Err(err) = std::fs::remove_file(e.path())
                && err.kind() != std::io::ErrorKind::NotFound
            {
                failed.push((e.path(), err));
            }
        }
    }
    let root = std::path::PathBuf::from(names.iox_root_path());
    if let Err(err) = std::fs::remove_dir_all(&root)
        && err.kind() != std::io::ErrorKind::NotFound
    {
        failed.push((root, err));
    }
    failed
}

/// What [`remove_domain_if_idle`] did.
#[derive(Debug)]
pub enum DomainCleanup {
    /// Nothing of the stack is left in /dev/shm or under its root path.
    Removed,
    /// A node of the stack is alive (e.g. a `hil setpoint`): the domain is in use and kept.
    InUse,
    /// These files could not be removed (path, OS error).
    Failed(Vec<(std::path::PathBuf, std::io::Error)>),
}

/// Remove the dead nodes' resources of the stack, then, if no node of it is alive, its
/// whole domain (the node counter iceoryx2 leaves in /dev/shm per prefix, the empty
/// directories of the root path). `hil run` calls it before it starts a stack (so that
/// no leftover, not even one planted by another process, is attached to) and after its
/// processes ended (so that nothing of the stack stays behind).
pub fn remove_domain_if_idle(names: &StackNames) -> super::Result<DomainCleanup> {
    super::remove_stale_nodes(names)?;
    if super::admin::any_node_not_dead(names)? {
        return Ok(DomainCleanup::InUse);
    }
    let failed = remove_domain(names);
    Ok(if failed.is_empty() {
        DomainCleanup::Removed
    } else {
        DomainCleanup::Failed(failed)
    })
}

/// How long [`wait_until_free`] waits, by default, for tools attached to a stack whose
/// loop has ended to let go: `hil ls` holds its nodes for at most 1.5 s, `hil top` lets go
/// within a second of the loop's end, a progress line ends with its run.
pub const ATTACHED_GRACE: std::time::Duration = std::time::Duration::from_secs(5);

/// Why [`wait_until_free`] refused the stack.
#[derive(Debug, thiserror::Error)]
pub enum ClaimError {
    /// A node of the loop (plant, controller, monitor, a bridge's) is alive.
    #[error(
        "stack `{stack}` is already running: node `{node}` (pid {pid}) is alive; stop it or choose another --stack"
    )]
    Running {
        /// Stack name.
        stack: String,
        /// The live node's name.
        node: String,
        /// Its process.
        pid: i32,
    },
    /// Tools stayed attached to a stack without a loop for the whole grace period.
    #[error(
        "stack `{stack}` has no loop running, but {attached} stayed attached to it for {waited_s} s; a run starts from an empty domain: end {} or choose another --stack",
        if *.count == 1 { "it" } else { "them" }
    )]
    Attached {
        /// Stack name.
        stack: String,
        /// The attached nodes, as "`top-812` (pid 812)", comma separated.
        attached: String,
        /// How many they are.
        count: usize,
        /// How long they were waited for (s).
        waited_s: u64,
    },
    /// The stack's nodes could not be listed.
    #[error(transparent)]
    Nodes(#[from] super::TransportError),
}

/// Refuse a stack whose loop runs: [`ClaimError::Running`] for its first live node of the
/// loop ([`super::is_loop_node`]); tools attached to it do not count.
pub fn refuse_running(names: &StackNames) -> Result<(), ClaimError> {
    refuse_running_in(names, &super::alive_nodes(names)?)
}

fn refuse_running_in(names: &StackNames, alive: &[super::NodeInfo]) -> Result<(), ClaimError> {
    match alive.iter().find(|n| n.is_loop()) {
        Some(n) => Err(ClaimError::Running {
            stack: names.stack().into(),
            node: n.name.clone(),
            pid: n.pid,
        }),
        None => Ok(()),
    }
}

/// Wait until no node of the stack is alive, so that a new loop can start from an empty
/// domain. A live node of the loop ([`super::is_loop_node`]) is refused at once. Tools
/// attached to the stack (`hil ls`, `hil top`, a progress line, `hil setpoint`) are waited
/// for up to `grace`: a watcher of the previous run (of `hil identify`'s estimation run,
/// say) lets go within a second or two of its end. `waiting` is called once, with the
/// attached nodes, if there is anything to wait for.
pub fn wait_until_free(
    names: &StackNames,
    grace: std::time::Duration,
    mut waiting: impl FnMut(&str),
) -> Result<(), ClaimError> {
    let t0 = std::time::Instant::now();
    let mut said = false;
    loop {
        let alive = super::alive_nodes(names)?;
        refuse_running_in(names, &alive)?;
        if alive.is_empty() {
            return Ok(());
        }
        let attached = alive
            .iter()
            .map(|n| format!("`{}` (pid {})", n.name, n.pid))
            .collect::<Vec<_>>()
            .join(", ");
        if t0.elapsed() >= grace {
            return Err(ClaimError::Attached {
                stack: names.stack().into(),
                attached,
                count: alive.len(),
                waited_s: grace.as_secs(),
            });
        }
        if !said {
            waiting(&attached);
            said = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: &str = "0354a209029e7d094a819e2d4030ea331e6caaf0";

    #[test]
    fn a_stack_owns_its_files_and_not_those_of_a_stack_its_prefix_starts() {
        let rig = StackNames::new("rig").unwrap();
        for own in [
            format!("hil_rig_{H}_1029966559949385380626417331358.dynamic"),
            format!(
                "hil_rig_{H}_316913097372173946157621324959_237684934913389282700971486367.connection"
            ),
            format!("hil_rig_{H}_node.0_10_0.global_mgmt"),
            "hil_rig_planted.global_mgmt".to_string(),
        ] {
            assert!(rig.owns_shm_file(&own), "{own}");
        }
        for other in [
            format!("hil_rig_2_{H}_1029966559949385380626417331358.dynamic"),
            format!("hil_rig_more-x_{H}_node.0_10_0.global_mgmt"),
            format!("hil_rig_{H}_{H}_node.0_10_0.global_mgmt"),
            format!("hil_rig_2@sim-pc_{H}_158456772343630557262980852895.event_mgmt"),
            format!("hil_rig@sim-pc_{H}_node.0_10_0.global_mgmt"),
            format!("hil_rigs_{H}.data"),
            "iox2_unrelated".to_string(),
        ] {
            assert!(!rig.owns_shm_file(&other), "{other}");
        }
        let long = StackNames::new(&format!("rig_{H}")).unwrap();
        assert!(long.owns_shm_file(&format!("hil_rig_{H}_{H}_node.0_10_0.global_mgmt")));
    }
}
