//! Bad use of the supervisor: every mistake gets a clear error and a non-zero exit,
//! before anything is started.

mod common;

use common::{supervisor, unique_prefix};

fn fails_with(args: &[&str], expected: &str) {
    let output = supervisor(args);
    assert!(!output.status.success(), "{args:?} succeeded");
    let error = String::from_utf8_lossy(&output.stderr);
    assert!(error.contains(expected), "{args:?}: {error}");
}

#[test]
fn unknown_stage_names_the_known_ones() {
    let prefix = unique_prefix("cli");
    fails_with(
        &["restart", "visoin", "--prefix", prefix.as_str()],
        "unknown stage \"visoin\": expected one of sim, vision, tracker",
    );
}

#[test]
fn missing_binary_is_named() {
    let empty = tempfile::tempdir().expect("temporary dir");
    let prefix = unique_prefix("cli");
    fails_with(
        &[
            "match",
            "--headless",
            "--prefix",
            prefix.as_str(),
            "--bin-dir",
            empty.path().to_str().expect("utf-8 path"),
        ],
        "stage binary not found",
    );
    assert!(prefix.shm_files().is_empty());
}

#[test]
fn bad_config_key_is_named() {
    let dir = tempfile::tempdir().expect("temporary dir");
    let config = dir.path().join("match.toml");
    std::fs::write(&config, "[camera]\nwidht = 640\n").expect("config");
    let prefix = unique_prefix("cli");
    fails_with(
        &[
            "match",
            "--headless",
            "--prefix",
            prefix.as_str(),
            "--config",
            config.to_str().expect("utf-8 path"),
        ],
        "widht",
    );
    std::fs::write(&config, "[sim.referee]\nhalf_duraton_s = 10.0\n").expect("config");
    fails_with(
        &["match", "--config", config.to_str().expect("utf-8 path")],
        "half_duraton_s",
    );
    std::fs::write(&config, "[sim.camera]\nnoise_sigma = 99.0\n").expect("config");
    fails_with(
        &["match", "--config", config.to_str().expect("utf-8 path")],
        "noise_sigma",
    );
    // Every stage's section is checked before any stage starts.
    for (text, named) in [
        ("[radio]\nwatchdog_ms = 500\n", "watchdog_ms"),
        ("[radio]\noutput = \"carrier-pigeon\"\n", "carrier-pigeon"),
        ("[tracker]\ngate = -1.0\n", "gate"),
        ("[strategy]\nagression = 1.0\n", "agression"),
        ("[vision]\ncolour_table = \"x\"\n", "colour_table"),
        ("[logger]\ncamera_evry = 2\n", "camera_evry"),
    ] {
        std::fs::write(&config, text).expect("config");
        fails_with(
            &["match", "--config", config.to_str().expect("utf-8 path")],
            named,
        );
    }
    std::fs::write(&config, "[supervisor]\nheartbeat_timeout_ms = 10\n").expect("config");
    fails_with(
        &["match", "--config", config.to_str().expect("utf-8 path")],
        "supervisor.heartbeat_timeout_ms",
    );
}

#[test]
fn bad_flags_are_named() {
    let prefix = unique_prefix("cli");
    fails_with(
        &["match", "--prefix", prefix.as_str(), "--duration=-3"],
        "supervisor.duration_s",
    );
    fails_with(
        &["match", "--prefix", "no/slashes"],
        "prefix \"no/slashes\"",
    );
}

#[test]
fn no_running_supervisor_is_said_so() {
    let prefix = unique_prefix("cli");
    fails_with(
        &["status", "--prefix", prefix.as_str()],
        "no supervisor is running on prefix",
    );
    fails_with(
        &["restart", "vision", "--prefix", prefix.as_str()],
        "no supervisor is running on prefix",
    );
}

#[test]
fn readme_configuration_example_is_accepted() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
        .expect("README.md");
    let start = readme.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let end = start + readme[start..].find("```").expect("end of the block");
    let config = stack::MatchConfig::parse(&readme[start..end], "README.md").expect("valid");
    let sim: sim::SimConfig = config.section("sim").expect("valid [sim]");
    assert_eq!(sim.referee.half_duration_s, 300.0);
    assert_eq!(config.supervisor.stop_timeout_ms, 900);
}
