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
    let sim: sim::SimConfig = config.stage().expect("valid [sim]");
    assert_eq!(sim.referee.half_duration_s, 300.0);
    assert_eq!(config.supervisor.stop_timeout_ms, 900);
}

#[test]
fn every_stage_binary_checks_its_own_section() {
    let dir = tempfile::tempdir().expect("temporary dir");
    let config = dir.path().join("match.toml");
    let config_arg = config.to_str().expect("utf-8 path");
    std::fs::write(&config, "[planner.errt]\nmax_iteratons = 10\n").expect("config");
    let output = std::process::Command::new(common::bin_dir().join("planner"))
        .args(["--check-config", config_arg])
        .output()
        .expect("run the planner");
    assert!(!output.status.success());
    let error = String::from_utf8_lossy(&output.stderr);
    assert!(
        error.contains("max_iteratons") && error.contains("[planner]"),
        "{error}"
    );
    // A section that is not the stage's own is another stage's business.
    let output = std::process::Command::new(common::bin_dir().join("tracker"))
        .args(["--check-config", config_arg])
        .output()
        .expect("run the tracker");
    assert!(output.status.success(), "{output:?}");
    std::fs::write(&config, "").expect("config");
    for stage in common::all_stages() {
        let output = std::process::Command::new(common::bin_dir().join(stage.name()))
            .args(["--check-config", config_arg])
            .output()
            .expect("run the stage");
        assert!(output.status.success(), "{stage}: {output:?}");
    }
}

#[test]
fn the_supervisor_asks_the_binaries_it_starts() {
    // The planner in this bin dir rejects every configuration; the supervisor must ask
    // it, not a copy of the planner's checks of its own.
    let bins = tempfile::tempdir().expect("bin dir");
    for stage in common::all_stages() {
        let link = bins.path().join(stage.name());
        if stage == ipc_types::StageId::Planner {
            std::fs::write(
                &link,
                "#!/bin/sh\necho 'error: this planner takes no configuration' >&2\nexit 1\n",
            )
            .expect("planted planner");
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&link, std::fs::Permissions::from_mode(0o755))
                .expect("executable");
        } else {
            std::os::unix::fs::symlink(common::bin_dir().join(stage.name()), &link).expect("link");
        }
    }
    let prefix = unique_prefix("cli");
    fails_with(
        &[
            "match",
            "--headless",
            "--prefix",
            prefix.as_str(),
            "--bin-dir",
            bins.path().to_str().expect("utf-8 path"),
        ],
        "planner rejects it: this planner takes no configuration",
    );
    assert!(prefix.shm_files().is_empty());
}

#[test]
fn supervisor_check_names_each_wrong_setting() {
    // A game controller to check against: the simulator's, alone, on a port of ours.
    let port = common::own_ports(8);
    let sim = common::LoneStage::start(
        "sim",
        "check-gc",
        &format!(
            "{}\n[sim.team_server]\naddress = \"127.0.0.1:{port}\"\n",
            common::TEST_CONFIG
        ),
    );
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            std::time::Instant::now() < deadline,
            "the game controller never listened"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let dir = tempfile::tempdir().expect("temporary dir");
    let check = |name: &str, team_client: &str| {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &path,
            format!(
                "[match]\nteam_name = \"{name}\"\nworld = \"external\"\nvision = \"network\"\nreferee = \"network\"\n\n\
                 [tracker.network]\nvision_port = {}\nreferee_port = {}\n\n[team_client]\n{team_client}\n",
                port + 1,
                port + 2
            ),
        )
        .expect("config");
        let output = supervisor(&["check", "--config", path.to_str().expect("utf-8")]);
        let said = String::from_utf8_lossy(&output.stdout).into_owned();
        (output.status.success(), said)
    };
    let controller = format!("address = \"127.0.0.1:{port}\"");

    // Our real name: the controller takes it; nothing sends vision or referee packets.
    let (holds, said) = check("RoboFEI", &controller);
    assert!(!holds, "{said}");
    assert!(
        said.contains(&format!(
            "ok    game controller 127.0.0.1:{port}: registered as \"RoboFEI\" (unverified)"
        )),
        "{said}"
    );
    assert!(
        said.contains(&format!(
            "FAIL  vision 224.5.23.2:{} on 127.0.0.1: no vision packet in 2 s",
            port + 1
        )),
        "{said}"
    );
    assert!(
        said.contains(&format!(
            "FAIL  referee 224.5.23.1:{} on 127.0.0.1: no referee packet in 2 s",
            port + 2
        )),
        "{said}"
    );
    assert!(said.contains("ok    radio output"), "{said}");

    // A name the controller does not know, with its reason.
    let (_, said) = check("Nobody", &controller);
    assert!(
        said.contains("registration refused: Invalid team name: 'Nobody'. Expecting one of these: [RoboFEI Basic team]"),
        "{said}"
    );
    // An address where no controller listens.
    let free = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port");
    let (_, said) = check("RoboFEI", &format!("address = \"{free}\""));
    assert!(
        said.contains(&format!(
            "FAIL  game controller {free}: {free}: Connection refused"
        )),
        "{said}"
    );
    // A key that is not a private key.
    let public = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("services/common/ssl-proto/tests/team-keys/Test Team.pub.pem");
    let (_, said) = check(
        "RoboFEI",
        &format!(
            "{controller}\nprivate_key = {:?}",
            public.display().to_string()
        ),
    );
    assert!(
        said.contains(
            "team-client  FAIL  configuration: in section [team_client]: private_key: key"
        ) && said.contains("RSA PRIVATE KEY"),
        "{said}"
    );
    drop(sim);
}
