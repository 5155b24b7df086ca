//! Stage processes: spawned in their own process group (Ctrl-C reaches only the
//! supervisor, which stops the stages in order) and tied to the supervisor's life, so
//! none outlives it, even if the supervisor is killed.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

use anyhow::{Context as _, Result, bail};
use ipc_types::StageId;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

/// Where each stage's binary is and what every one is started with.
pub struct Launcher {
    bin_dir: PathBuf,
    prefix: String,
    config_path: PathBuf,
    log_dir: Option<PathBuf>,
    sim_resume: Option<PathBuf>,
}

impl Launcher {
    /// A launcher for binaries in `bin_dir`; stage output goes to `log_dir/<stage>.log`
    /// when given, else to the supervisor's own stderr.
    pub fn new(
        bin_dir: PathBuf,
        prefix: &str,
        config_path: PathBuf,
        log_dir: Option<PathBuf>,
    ) -> Self {
        Self {
            bin_dir,
            prefix: prefix.to_owned(),
            config_path,
            log_dir,
            sim_resume: None,
        }
    }

    /// From now on the simulator starts by resuming from the snapshot at `path`.
    pub fn set_resume(&mut self, path: PathBuf) {
        self.sim_resume = Some(path);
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

    /// Starts `stage`.
    pub fn spawn(&self, stage: StageId) -> Result<StageProcess> {
        let binary = self.binary(stage);
        let mut command = Command::new(&binary);
        command
            .arg("--prefix")
            .arg(&self.prefix)
            .arg("--config")
            .arg(&self.config_path)
            .stdin(Stdio::null())
            .process_group(0);
        if let (StageId::Sim, Some(snapshot)) = (stage, &self.sim_resume) {
            command.arg("--resume").arg(snapshot);
        }
        if let Some(dir) = &self.log_dir {
            let log = log_file(dir, stage)?;
            command.stdout(log.try_clone()?).stderr(log);
        }
        let supervisor = std::process::id();
        // SAFETY: the closure runs between fork and exec and only makes async-signal-safe
        // calls (prctl, getppid).
        unsafe {
            command.pre_exec(move || {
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
        Ok(StageProcess {
            pid: child.id(),
            child,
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
}

impl StageProcess {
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
