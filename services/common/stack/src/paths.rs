//! Where the stack keeps its files, and why there.
//!
//! **Runtime files** (a match's resolved configuration, the iceoryx2 node and service
//! records, the logger's file pointer, the simulator's snapshot) steer the processes of
//! a match, so no other user of the machine may plant or replace them. They live in a
//! private directory, `$XDG_RUNTIME_DIR/ssl`, else `/dev/shm/ssl-<uid>`, else
//! `/tmp/ssl-<uid>` ([`runtime_root`]), created with mode 0700. Memory before disk:
//! iceoryx2 creates and fsyncs a file for every port, and on a disk each fsync took
//! 0.2 to 1.6 ms, most of what a promoted standby spent opening its ports. A directory found there that is a symbolic link, belongs to
//! another user or is open to others is refused with an error naming it, never used.
//!
//! **Data** (recordings, stage logs) must survive a reboot and can be large (a camera
//! log is about 14 GB an hour), so it goes to `$XDG_DATA_HOME/ssl-stack`, else
//! `~/.local/share/ssl-stack`, not under the temporary directory (RAM on many
//! systems).

use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _, PermissionsExt as _};
use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};

/// The variable naming the user's private runtime directory.
pub const RUNTIME_ENV: &str = "XDG_RUNTIME_DIR";

/// The variable naming the user's data directory.
pub const DATA_ENV: &str = "XDG_DATA_HOME";

/// The stack's directory under the data root.
const STACK_DIR: &str = "ssl-stack";

/// Longest runtime root. iceoryx2 puts each event socket at
/// `<root>/<prefix>/<prefix>_<u128>.event` and a Unix socket path has at most 107
/// bytes: 107 - (1 + 20 + 1 + 21 + 39 + 6) with the longest prefix and id.
pub const MAX_RUNTIME_ROOT_LEN: usize = 107 - (2 * crate::config::MAX_PREFIX_LEN + 48);

/// The machine's shared-memory directory, in RAM: iceoryx2's segments are there too.
const MEMORY_DIR: &str = "/dev/shm";

/// The private directory of all runtime files of this user's stacks (not created).
pub fn runtime_root() -> PathBuf {
    let memory = Path::new(MEMORY_DIR);
    runtime_root_in(
        std::env::var_os(RUNTIME_ENV).map(PathBuf::from).as_deref(),
        memory.is_dir().then_some(memory),
        &std::env::temp_dir(),
    )
}

/// [`runtime_root`] for a given `$XDG_RUNTIME_DIR` (ignored unless absolute, as the
/// XDG specification says), shared-memory directory (if the machine has one) and
/// temporary directory: the first of `$XDG_RUNTIME_DIR/ssl`, `/dev/shm/ssl-<uid>`,
/// `$TMPDIR/ssl-<uid>` and `/tmp/ssl-<uid>` short enough for the socket paths
/// ([`MAX_RUNTIME_ROOT_LEN`]).
pub fn runtime_root_in(
    xdg_runtime_dir: Option<&Path>,
    memory_dir: Option<&Path>,
    temp_dir: &Path,
) -> PathBuf {
    let own = format!("ssl-{}", nix::unistd::geteuid());
    let xdg = xdg_runtime_dir
        .filter(|dir| dir.is_absolute())
        .map(|dir| dir.join("ssl"));
    xdg.into_iter()
        .chain(memory_dir.map(|dir| dir.join(&own)))
        .chain([temp_dir.join(&own)])
        .find(|root| root.as_os_str().len() <= MAX_RUNTIME_ROOT_LEN)
        .unwrap_or_else(|| Path::new("/tmp").join(own))
}

/// The runtime directory of the stack under `prefix` (not created): iceoryx2's node,
/// service and event records and the match's own run files.
pub fn run_dir(prefix: &str) -> PathBuf {
    runtime_root().join(prefix)
}

/// [`run_dir`], created private (with the root) and checked.
pub fn private_run_dir(prefix: &str) -> Result<PathBuf> {
    let root = runtime_root();
    private_dir(&root)?;
    let dir = root.join(prefix);
    private_dir(&dir)?;
    Ok(dir)
}

/// The root of recordings and stage logs (not created).
pub fn data_dir() -> Result<PathBuf> {
    let absolute = |name: &str| {
        std::env::var_os(name)
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
    };
    if let Some(dir) = absolute(DATA_ENV) {
        return Ok(dir.join(STACK_DIR));
    }
    match absolute("HOME") {
        Some(home) => Ok(home.join(".local/share").join(STACK_DIR)),
        None => bail!(
            "no data directory: neither {DATA_ENV} nor HOME is an absolute path; set logger.directory"
        ),
    }
}

/// Creates `dir` (its parent must exist) with mode 0700, or checks the one found there:
/// a real directory, not a symbolic link, owned by this user, closed to others.
pub fn private_dir(dir: &Path) -> Result<()> {
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(e).with_context(|| format!("creating {}", dir.display())),
    }
    // `symlink_metadata` describes the link itself, so a planted link is seen as one.
    let found =
        std::fs::symlink_metadata(dir).with_context(|| format!("checking {}", dir.display()))?;
    let me = nix::unistd::geteuid().as_raw();
    if found.file_type().is_symlink() {
        bail!(
            "{} is a symbolic link; the stack's runtime directory must be a directory of its own (remove it)",
            dir.display()
        );
    }
    if !found.is_dir() {
        bail!("{} is not a directory (remove it)", dir.display());
    }
    if found.uid() != me {
        bail!(
            "{} belongs to user {}, not to this user ({me}); another user may have planted it (remove it, or set {RUNTIME_ENV})",
            dir.display(),
            found.uid()
        );
    }
    let mode = found.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        bail!(
            "{} has mode {mode:03o}: open to other users; it must be 700 (chmod 700 it)",
            dir.display()
        );
    }
    Ok(())
}

/// The files under `dir`, at any depth, without following symbolic links: a link is
/// listed as a file (removing it removes the link), never entered.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut dirs = vec![dir.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            // `DirEntry::file_type` does not follow links, unlike `Path::is_dir`.
            match entry.file_type() {
                Ok(kind) if kind.is_dir() => dirs.push(entry.path()),
                Ok(_) => found.push(entry.path()),
                Err(_) => {}
            }
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("paths-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch directory");
        dir
    }

    #[test]
    fn the_runtime_root_is_the_xdg_directory_else_a_directory_of_the_user() {
        let (tmp, shm) = (Path::new("/tmp"), Some(Path::new("/dev/shm")));
        assert_eq!(
            runtime_root_in(Some(Path::new("/run/user/1000")), shm, tmp),
            Path::new("/run/user/1000/ssl")
        );
        let uid = nix::unistd::geteuid();
        let (in_memory, own) = (format!("/dev/shm/ssl-{uid}"), format!("/tmp/ssl-{uid}"));
        assert_eq!(runtime_root_in(None, shm, tmp), Path::new(&in_memory));
        assert_eq!(runtime_root_in(None, None, tmp), Path::new(&own));
        // The XDG specification: a relative value is ignored.
        assert_eq!(
            runtime_root_in(Some(Path::new("run")), None, tmp),
            Path::new(&own)
        );
        // Too long for a socket path: the next that fits.
        let deep = Path::new("/home/someone/a/rather/deep/place");
        assert_eq!(
            runtime_root_in(Some(deep), Some(deep), deep),
            Path::new(&own)
        );
        assert!(MAX_RUNTIME_ROOT_LEN >= "/run/user/10000/ssl".len());
    }

    #[test]
    fn a_new_private_directory_is_closed_to_others() {
        let base = scratch("new");
        let dir = base.join("private");
        private_dir(&dir).expect("created");
        let mode = std::fs::metadata(&dir)
            .expect("exists")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o700);
        private_dir(&dir).expect("found again and accepted");
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn a_planted_symbolic_link_is_refused() {
        let base = scratch("link");
        let elsewhere = base.join("elsewhere");
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&elsewhere)
            .expect("target");
        let dir = base.join("private");
        std::os::unix::fs::symlink(&elsewhere, &dir).expect("link");
        let error = private_dir(&dir).expect_err("a link is refused");
        assert!(format!("{error:#}").contains("symbolic link"), "{error:#}");
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn a_directory_open_to_others_is_refused() {
        let base = scratch("open");
        let dir = base.join("private");
        std::fs::create_dir(&dir).expect("dir");
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).expect("chmod");
        let error = private_dir(&dir).expect_err("mode 777 is refused");
        assert!(format!("{error:#}").contains("mode 777"), "{error:#}");
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn a_directory_of_another_user_is_refused() {
        // Only a privileged process can make a directory another user's.
        let base = scratch("owner");
        let dir = base.join("private");
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&dir)
            .expect("dir");
        let nobody = nix::unistd::Uid::from_raw(65534);
        if nix::unistd::chown(&dir, Some(nobody), None).is_err() {
            eprintln!("not privileged: the owner check is covered where tests run as root");
            let _ = std::fs::remove_dir_all(base);
            return;
        }
        let error = private_dir(&dir).expect_err("a foreign owner is refused");
        assert!(
            format!("{error:#}").contains("belongs to user 65534"),
            "{error:#}"
        );
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn listing_files_never_enters_a_symbolic_link() {
        let base = scratch("list");
        let outside = base.join("outside");
        std::fs::create_dir(&outside).expect("outside");
        std::fs::write(outside.join("precious"), b"keep").expect("file");
        let inside = base.join("inside");
        std::fs::create_dir_all(inside.join("sub")).expect("inside");
        std::fs::write(inside.join("sub/record"), b"x").expect("record");
        std::os::unix::fs::symlink(&outside, inside.join("link")).expect("link");
        let mut found = files_under(&inside);
        found.sort();
        assert_eq!(found, vec![inside.join("link"), inside.join("sub/record")]);
        let _ = std::fs::remove_dir_all(base);
    }
}
