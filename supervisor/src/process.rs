//! Stage processes: spawned in their own process group (Ctrl-C reaches only the
//! supervisor, which stops the stages in order) and tied to the supervisor's life, so
//! none outlives it, even if the supervisor is killed. Each comes with a pidfd, so the
//! supervisor's WaitSet wakes the moment one dies instead of finding out by polling.

use std::fs::File;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::fs::MetadataExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

use anyhow::{Context as _, Result, bail};
use ipc_types::StageId;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

/// Whether a process is to be the stage at once or its warm standby.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Runs the stage.
    Active,
    /// Loads, then waits to be promoted (`--standby`; see `runtime::standby`).
    Standby,
}

/// Where each stage's binary is and what every one is started with.
pub struct Launcher {
    bin_dir: PathBuf,
    prefix: String,
    config_path: PathBuf,
    log_dir: Option<PathBuf>,
    sim_snapshot: PathBuf,
    sim_resumes: bool,
}

impl Launcher {
    /// A launcher for binaries in `bin_dir`; stage output goes to `log_dir/<stage>.log`
    /// when given, else to the supervisor's own stderr. A restarted simulator resumes
    /// from `sim_snapshot`.
    pub fn new(
        bin_dir: PathBuf,
        prefix: &str,
        config_path: PathBuf,
        sim_snapshot: PathBuf,
        log_dir: Option<PathBuf>,
    ) -> Self {
        Self {
            bin_dir,
            prefix: prefix.to_owned(),
            config_path,
            log_dir,
            sim_snapshot,
            sim_resumes: false,
        }
    }

    /// Where the simulator's snapshot is written for the next simulator.
    pub fn sim_snapshot(&self) -> &Path {
        &self.sim_snapshot
    }

    /// From now on the simulator starts by resuming from the snapshot. A standby
    /// simulator always reads it, if it exists, when it is promoted.
    pub fn resume_sim(&mut self) {
        self.sim_resumes = true;
    }

    /// The path of a stage's binary.
    pub fn binary(&self, stage: StageId) -> PathBuf {
        self.bin_dir.join(stage.name())
    }

    /// Fails, naming every one, if a stage binary is missing.
    pub fn check_binaries(&self, stages: &[StageId]) -> Result<()> {
        let missing: Vec<String> = stages
            .iter()
            .map(|&stage| self.binary(stage))
            .filter(|path| !path.is_file())
            .map(|path| path.display().to_string())
            .collect();
        if !missing.is_empty() {
            bail!(
                "stage binary not found: {} (build them with `cargo build --release --workspace --bins`, or point --bin-dir at them)",
                missing.join(", ")
            );
        }
        Ok(())
    }

    /// Asks every binary of `stages` whether it accepts the configuration it is about
    /// to be started with (`--check-config`, all at once); fails naming each stage that
    /// does not and what it said.
    pub fn check_config(&self, stages: &[StageId]) -> Result<()> {
        let mut rejected = Vec::new();
        for (stage, output) in self.run_each(stages, "--check-config")? {
            if !output.status.success() {
                let said = String::from_utf8_lossy(&output.stderr);
                let said = said.trim().trim_start_matches("error: ");
                rejected.push(format!("{stage} rejects it: {said}"));
            }
        }
        if !rejected.is_empty() {
            bail!(
                "the match configuration {}: {}",
                self.config_path.display(),
                rejected.join("; ")
            );
        }
        Ok(())
    }

    /// Runs `--check-match` on every binary of `stages` at once; what each printed, and
    /// whether all its checks held.
    pub fn check_match(&self, stages: &[StageId]) -> Result<Vec<(StageId, bool, String)>> {
        Ok(self
            .run_each(stages, "--check-match")?
            .into_iter()
            .map(|(stage, output)| {
                let said = String::from_utf8_lossy(&output.stdout).into_owned();
                (stage, output.status.success(), said)
            })
            .collect())
    }

    /// Runs `<binary> <flag> <configuration>` for every stage of `stages` at once, and
    /// what each printed and how it exited.
    fn run_each(
        &self,
        stages: &[StageId],
        flag: &str,
    ) -> Result<Vec<(StageId, std::process::Output)>> {
        let children = stages
            .iter()
            .map(|&stage| {
                let binary = self.binary(stage);
                Command::new(&binary)
                    .arg(flag)
                    .arg(&self.config_path)
                    .stdin(Stdio::null())
                    .stdout(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .with_context(|| format!("starting {} {flag}", binary.display()))
                    .map(|child| (stage, child))
            })
            .collect::<Result<Vec<_>>>()?;
        children
            .into_iter()
            .map(|(stage, child)| {
                let output = child
                    .wait_with_output()
                    .with_context(|| format!("{stage} {flag}"))?;
                Ok((stage, output))
            })
            .collect()
    }

    /// Starts a process of `stage` in `role`.
    pub fn spawn(&self, stage: StageId, role: Role) -> Result<StageProcess> {
        let binary = self.binary(stage);
        let stamp = BinaryStamp::of(&binary)?;
        let mut command = Command::new(&binary);
        command
            .arg("--prefix")
            .arg(&self.prefix)
            .arg("--config")
            .arg(&self.config_path)
            .stdin(Stdio::null())
            .process_group(0);
        let standby = role == Role::Standby;
        if standby {
            command.arg("--standby");
        }
        if stage == StageId::Sim && (self.sim_resumes || standby) {
            command.arg("--resume").arg(&self.sim_snapshot);
        }
        if let Some(dir) = &self.log_dir {
            let log = log_file(dir, stage)?;
            command.stdout(log.try_clone()?).stderr(log);
        }
        let supervisor = std::process::id();
        // SAFETY: the closure runs between fork and exec and only makes async-signal-safe
        // calls (pthread_sigmask, prctl, getppid).
        unsafe {
            command.pre_exec(move || {
                // A standby's signals wait for it from before exec: a promotion or the
                // SIGTERM below arriving while it loads is an order, not a death.
                if standby {
                    runtime::standby::block_standby_signals()?;
                }
                nix::sys::prctl::set_pdeathsig(Signal::SIGTERM)?;
                // The supervisor may have died before the line above took effect.
                if nix::unistd::getppid().as_raw() as u32 != supervisor {
                    return Err(std::io::Error::other("supervisor is gone"));
                }
                Ok(())
            });
        }
        let child = command
            .spawn()
            .with_context(|| format!("starting {}", binary.display()))?;
        let pid = child.id();
        Ok(StageProcess {
            pidfd: pidfd_open(pid),
            pid,
            child,
            binary: (binary, stamp),
        })
    }
}

/// A pidfd of process `pid`: readable once the process has exited. `None` where the
/// kernel has none (before Linux 5.3): the supervisor's loop then finds deaths on its
/// next pass instead.
fn pidfd_open(pid: u32) -> Option<OwnedFd> {
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    let fd = RawFd::try_from(fd).ok().filter(|&fd| fd >= 0)?;
    // SAFETY: the descriptor was just returned to us and is owned by nobody else.
    Some(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Which file a binary was: a standby started from an older build is not promoted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct BinaryStamp {
    device: u64,
    inode: u64,
    len: u64,
    modified_ns: i128,
}

impl BinaryStamp {
    fn of(path: &Path) -> Result<Self> {
        let meta =
            std::fs::metadata(path).with_context(|| format!("reading {}", path.display()))?;
        Ok(Self {
            device: meta.dev(),
            inode: meta.ino(),
            len: meta.len(),
            modified_ns: i128::from(meta.mtime()) * 1_000_000_000 + i128::from(meta.mtime_nsec()),
        })
    }
}

fn log_file(dir: &Path, stage: StageId) -> Result<File> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(format!("{}.log", stage.name()));
    File::options()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))
}

/// One running stage process.
pub struct StageProcess {
    child: Child,
    /// Its process id.
    pub pid: u32,
    pidfd: Option<OwnedFd>,
    /// The binary it was started from, and which file that was then.
    binary: (PathBuf, BinaryStamp),
}

impl StageProcess {
    /// Its pidfd, readable once it has exited (see [`pidfd_open`]).
    pub fn pidfd(&self) -> Option<RawFd> {
        self.pidfd.as_ref().map(AsRawFd::as_raw_fd)
    }

    /// Whether its binary is still the file it was started from: a rebuilt binary
    /// means a standby of this process would run old code.
    pub fn binary_is_current(&self) -> bool {
        BinaryStamp::of(&self.binary.0).is_ok_and(|now| now == self.binary.1)
    }

    /// Promotes a standby (see `runtime::standby`); false if the signal could not be
    /// sent (the process is gone).
    pub fn promote(&self) -> bool {
        kill(Pid::from_raw(self.pid as i32), runtime::standby::PROMOTE).is_ok()
    }

    /// Reaps the process if it exited.
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// Asks the process to stop cleanly.
    pub fn terminate(&self) {
        // The process may already be gone; then there is nothing to stop.
        let _ = kill(Pid::from_raw(self.pid as i32), Signal::SIGTERM);
    }

    /// Kills the process and reaps it.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        let _ = self.child.kill();
        self.child.wait().ok()
    }
}

/// Puts the supervisor, and so every stage it starts (the policy is inherited), under
/// SCHED_FIFO at `priority`.
pub fn run_realtime(priority: u32) -> Result<()> {
    let param = libc::sched_param {
        sched_priority: priority as i32,
    };
    // SAFETY: sched_setscheduler only reads `param`, which outlives the call.
    let result = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if result != 0 {
        let error = std::io::Error::last_os_error();
        bail!(
            "cannot run under SCHED_FIFO at priority {priority}: {error} \
             (realtime scheduling needs CAP_SYS_NICE: run as root, or `setcap cap_sys_nice+ep` the supervisor)"
        );
    }
    Ok(())
}

/// Says how a process ended, for logs and the table.
pub fn describe_exit(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with status {code}"),
        (None, Some(signal)) => match Signal::try_from(signal) {
            Ok(signal) => format!("killed by {signal}"),
            Err(_) => format!("killed by signal {signal}"),
        },
        _ => "ended".to_owned(),
    }
}
