//! One stack's corner of iceoryx2: its prefix, configuration, service names and the
//! removal of what dead processes leave behind.
//!
//! Every stack (a match, a test, a benchmark) runs under a [`Prefix`]. It becomes the
//! iceoryx2 file-name prefix and names the stack's private run directory, which holds
//! its node, service and event records and the match's run files, so two stacks on one
//! machine never see each other, and removing a stack's resources is removing its
//! files.

use std::path::PathBuf;

use anyhow::{Context as _, Result, anyhow};
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use stack::config::{DEFAULT_PREFIX, PREFIX_ENV};

/// Where iceoryx2 keeps the shared-memory files of every stack.
const SHM_DIR: &str = "/dev/shm";

/// The name that isolates one stack's shared memory from every other's.
///
/// Its name follows [`stack::config::check_prefix`].
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Prefix(String);

impl Prefix {
    /// Checks and wraps a prefix name.
    pub fn new(name: &str) -> Result<Self> {
        stack::config::check_prefix(name)?;
        Ok(Self(name.to_owned()))
    }

    /// The prefix from `SSL_PREFIX`, or the default.
    pub fn from_env() -> Result<Self> {
        Self::new(&std::env::var(PREFIX_ENV).unwrap_or_else(|_| DEFAULT_PREFIX.to_owned()))
    }

    /// The prefix as given.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The iceoryx2 configuration of this stack; creates (or checks) the private run
    /// directory its records go in.
    pub fn iceoryx_config(&self) -> Result<Config> {
        let root = format!("{}/", self.private_run_dir()?.display());
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.file_prefix().as_bytes())
            .map_err(|e| anyhow!("prefix {}: {e:?}", self.0))?;
        config.global.set_root_path(
            &iceoryx2::prelude::Path::new(root.as_bytes())
                .map_err(|e| anyhow!("root path {root}: {e:?}"))?,
        );
        // Checking every node of a service for death on each open cost a restarted stage
        // about 1 ms a port. The supervisor removes a dead stage's resources as soon as
        // its pidfd says it died, and a port that finds its slots held by a dead node
        // removes them itself ([`retry_after_removing_dead_nodes`]).
        config.global.service.cleanup_dead_nodes_on_open = false;
        Ok(config)
    }

    /// This stack's private run directory ([`stack::paths::run_dir`]): its node,
    /// service and event records, and the match's run files.
    pub fn run_dir(&self) -> PathBuf {
        stack::paths::run_dir(&self.0)
    }

    /// [`Prefix::run_dir`], created private or checked.
    pub fn private_run_dir(&self) -> Result<PathBuf> {
        stack::paths::private_run_dir(&self.0)
    }

    /// The shared-memory files this stack has now, `*_global_mgmt` included.
    pub fn shm_files(&self) -> Vec<PathBuf> {
        let start = self.file_prefix();
        std::fs::read_dir(SHM_DIR)
            .map(|entries| {
                entries
                    .filter_map(|entry| entry.ok())
                    .filter(|entry| entry.file_name().to_string_lossy().starts_with(&start))
                    .map(|entry| entry.path())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// What this stack leaves on the machine beyond the one tiny `*_global_mgmt` file
    /// iceoryx2 keeps per prefix: shared-memory files and the files of its run
    /// directory (records, the match's configuration). Symbolic links are listed, never
    /// followed.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut found: Vec<PathBuf> = self
            .shm_files()
            .into_iter()
            .filter(|path| !path.to_string_lossy().ends_with("global_mgmt"))
            .collect();
        found.extend(stack::paths::files_under(&self.run_dir()));
        found
    }

    /// Removes everything [`Prefix::leftovers`] lists and the run directory (a link
    /// found there is removed, not what it points to). Only for when no process of
    /// this stack runs any more.
    pub fn remove_leftovers(&self) -> Result<()> {
        for path in self.leftovers() {
            match std::fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e).with_context(|| format!("removing {}", path.display())),
            }
        }
        match std::fs::remove_dir_all(self.run_dir()) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(e).with_context(|| format!("removing {}", self.run_dir().display()))
            }
            _ => Ok(()),
        }
    }

    /// Creates an iceoryx2 node of this stack.
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>> {
        let node_name = NodeName::new(name).map_err(|e| anyhow!("node name {name}: {e:?}"))?;
        NodeBuilder::new()
            .config(&self.iceoryx_config()?)
            .name(&node_name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| anyhow!("creating node {name} under prefix {}: {e:?}", self.0))
    }

    /// Live nodes of this stack as (node name, process id).
    pub fn live_nodes(&self) -> Result<Vec<(String, u32)>> {
        let config = self.iceoryx_config()?;
        let mut nodes = Vec::new();
        Node::<ipc::Service>::list(&config, |state| {
            if let NodeState::Alive(view) = state
                && let Some(details) = view.details()
            {
                nodes.push((
                    details.name().as_str().to_owned(),
                    details.process_id().value() as u32,
                ));
            }
            CallbackProgression::Continue
        })
        .map_err(|e| anyhow!("listing nodes under prefix {}: {e:?}", self.0))?;
        Ok(nodes)
    }

    /// Nodes of this stack whose process died and whose resources are still there.
    pub fn dead_node_count(&self) -> Result<usize> {
        let config = self.iceoryx_config()?;
        let mut dead = 0;
        Node::<ipc::Service>::list(&config, |state| {
            if let NodeState::Dead(_) = state {
                dead += 1;
            }
            CallbackProgression::Continue
        })
        .map_err(|e| anyhow!("listing nodes under prefix {}: {e:?}", self.0))?;
        Ok(dead)
    }

    /// Removes the resources of this stack's dead nodes; returns how many were removed.
    pub fn remove_dead_nodes(&self) -> Result<u64> {
        remove_dead_nodes(&self.iceoryx_config()?)
            .map_err(|e| anyhow!("listing nodes under prefix {}: {e}", self.0))
    }

    fn file_prefix(&self) -> String {
        format!("{}_", self.0)
    }
}

impl std::fmt::Display for Prefix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Removes the resources of the dead nodes under `config`; how many were removed.
fn remove_dead_nodes(config: &Config) -> Result<u64> {
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow!("{e:?}"))?;
    let mut removed = 0;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            removed += 1;
        }
    }
    Ok(removed)
}

/// Creates a port with `create`. If that fails, its slots may be held by a dead
/// process's ports that nothing removed yet, or that another process is removing right
/// now (the supervisor, a new node): removes the dead nodes of `node`'s stack and tries
/// again, for up to [`PORT_RETRY`].
pub(crate) fn retry_after_removing_dead_nodes<P, E>(
    node: &Node<ipc::Service>,
    mut create: impl FnMut() -> Result<P, E>,
) -> Result<P, E> {
    let started = std::time::Instant::now();
    loop {
        match create() {
            Ok(port) => return Ok(port),
            Err(error) if started.elapsed() >= PORT_RETRY => return Err(error),
            Err(_) => {
                // The last try's error says what is wrong if nothing is found to remove.
                if remove_dead_nodes(node.config()).is_ok_and(|removed| removed == 0) {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
        }
    }
}

/// How long a port's creation is retried while dead nodes' resources are removed.
const PORT_RETRY: std::time::Duration = std::time::Duration::from_millis(500);

/// The service name of a topic: the layout version keeps incompatible binaries apart.
pub fn service_name(topic: &str) -> Result<ServiceName> {
    let name = format!("ssl/v{}/{topic}", ipc_types::LAYOUT_VERSION);
    ServiceName::new(&name).map_err(|e| anyhow!("service name {name}: {e:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_checked() {
        assert!(Prefix::new("match-1").is_ok());
        assert!(Prefix::new(&"x".repeat(stack::config::MAX_PREFIX_LEN)).is_ok());
        for bad in [
            "",
            "a_b",
            "a/b",
            "ünï",
            &"x".repeat(stack::config::MAX_PREFIX_LEN + 1),
        ] {
            let error = Prefix::new(bad).expect_err(bad).to_string();
            assert!(error.contains("prefix"), "{error}");
        }
    }

    #[test]
    fn event_socket_paths_fit_the_unix_limit() {
        let longest = Prefix::new(&"x".repeat(stack::config::MAX_PREFIX_LEN)).expect("valid");
        let socket =
            longest
                .run_dir()
                .join(format!("{}{}.event", longest.file_prefix(), u128::MAX));
        assert!(socket.as_os_str().len() <= 107, "{}", socket.display());
    }

    #[test]
    fn removing_leftovers_never_follows_a_symbolic_link() {
        let prefix = Prefix::new(&format!("links-{}", std::process::id())).expect("valid");
        let run_dir = prefix.private_run_dir().expect("run directory");
        let outside = std::env::temp_dir().join(format!("outside-{prefix}"));
        std::fs::create_dir_all(outside.join("deeper")).expect("outside");
        std::fs::write(outside.join("deeper/precious"), b"keep").expect("file");
        std::os::unix::fs::symlink(&outside, run_dir.join("planted")).expect("link");
        std::fs::write(run_dir.join("match.toml"), b"").expect("run file");

        let mut found = prefix.leftovers();
        found.sort();
        assert_eq!(
            found,
            vec![run_dir.join("match.toml"), run_dir.join("planted")]
        );
        prefix.remove_leftovers().expect("removed");
        assert!(!run_dir.exists());
        assert!(outside.join("deeper/precious").exists());
        let _ = std::fs::remove_dir_all(outside);
    }

    #[test]
    fn one_prefix_is_never_the_start_of_another() {
        let a = Prefix::new("a").expect("valid");
        let ab = Prefix::new("a-b").expect("valid");
        assert!(!ab.file_prefix().starts_with(&a.file_prefix()));
        assert_ne!(a.run_dir(), ab.run_dir());
    }

    #[test]
    fn service_names_carry_the_layout_version() {
        let name = service_name("camera").expect("valid");
        assert_eq!(
            name.as_str(),
            format!("ssl/v{}/camera", ipc_types::LAYOUT_VERSION)
        );
    }
}
