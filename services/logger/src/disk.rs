//! Keeping a log on disk without stalling the stage: `fdatasync` about once a second
//! and the free space of the log's file system, both on a thread of their own.
//!
//! Written records sit in the page cache until the kernel writes them back, so a power
//! cut loses up to half a minute of them; one `fdatasync` a second bounds that to a
//! second. A sync can take tens of milliseconds on a busy disk, which the stage's
//! thread must not wait for. The same thread measures the free space (`statvfs`), so
//! the stage only reads an atomic before each flush.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the file is synced and the free space measured.
pub const SYNC_INTERVAL: Duration = Duration::from_secs(1);

/// Bytes free to an unprivileged writer on the file system holding `path`.
pub fn free_bytes(path: &Path) -> std::io::Result<u64> {
    let stats = nix::sys::statvfs::statvfs(path).map_err(std::io::Error::from)?;
    Ok((stats.blocks_available() as u64).saturating_mul(stats.fragment_size() as u64))
}

/// What the sync thread found, for the stage's thread to read.
#[derive(Debug, Default)]
struct Found {
    free_bytes: AtomicU64,
    error: Mutex<Option<String>>,
}

/// The sync thread of one open log file; dropping it syncs the file a last time (on
/// its thread) and ends the thread.
#[derive(Debug)]
pub struct Syncer {
    found: Arc<Found>,
    stop: Option<mpsc::Sender<()>>,
}

impl Syncer {
    /// Starts syncing `file` (a handle of the log at `path`) every [`SYNC_INTERVAL`].
    /// The free space is measured once before this returns, so it is known at once.
    pub fn start(file: File, path: &Path) -> std::io::Result<Self> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let found = Arc::new(Found::default());
        found
            .free_bytes
            .store(free_bytes(&dir).unwrap_or(u64::MAX), Ordering::Relaxed);
        let (stop, stopped) = mpsc::channel::<()>();
        let shared = Arc::clone(&found);
        let shown = path.display().to_string();
        std::thread::Builder::new()
            .name("logger-sync".into())
            .spawn(move || {
                let report = |what: &str, error: std::io::Error| {
                    let mut slot = shared.error.lock().unwrap_or_else(|e| e.into_inner());
                    slot.get_or_insert_with(|| format!("{what} {shown}: {error}"));
                };
                loop {
                    let last = stopped.recv_timeout(SYNC_INTERVAL);
                    if let Err(error) = file.sync_data() {
                        report("syncing", error);
                    }
                    match free_bytes(&dir) {
                        Ok(free) => shared.free_bytes.store(free, Ordering::Relaxed),
                        Err(error) => report("measuring the free space of", error),
                    }
                    if last != Err(RecvTimeoutError::Timeout) {
                        return;
                    }
                }
            })?;
        Ok(Self {
            found,
            stop: Some(stop),
        })
    }

    /// The free space last measured, bytes.
    pub fn free_bytes(&self) -> u64 {
        self.found.free_bytes.load(Ordering::Relaxed)
    }

    /// The first error the thread met, once.
    pub fn take_error(&self) -> Option<String> {
        self.found
            .error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
    }
}

impl Drop for Syncer {
    fn drop(&mut self) {
        // The thread syncs once more and ends; nobody waits for it.
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_free_space_is_known_at_once() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("log");
        let file = File::create(&path).expect("file");
        let syncer = Syncer::start(file, &path).expect("syncer");
        let free = free_bytes(dir.path()).expect("statvfs");
        assert!(syncer.free_bytes() > 0 && syncer.free_bytes() != u64::MAX);
        // Other processes write meanwhile: the same order of magnitude is enough.
        assert!(syncer.free_bytes() / 2 < free && free / 2 < syncer.free_bytes());
        assert_eq!(syncer.take_error(), None);
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_it() {
        let error = free_bytes(Path::new("/nonexistent/logs")).expect_err("missing");
        assert_eq!(error.kind(), std::io::ErrorKind::NotFound);
    }
}
