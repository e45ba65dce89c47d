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
}

/// Remove a stack's whole iceoryx2 domain: every `/dev/shm/<prefix>*` file and its root
/// path. For tests and benchmarks that clean up after themselves, once every node of the
/// stack is gone (a running stack loses its services); errors are ignored (nothing to
/// remove is fine).
pub fn remove_domain(names: &StackNames) {
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name()
                .to_string_lossy()
                .starts_with(&names.iox_prefix())
            {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(names.iox_root_path());
}
