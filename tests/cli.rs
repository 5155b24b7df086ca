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
