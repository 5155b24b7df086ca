//! The team protocol's framing and signatures, against the game controller's own test
//! keys (`tests/team-keys/`) and against `openssl`, which signs and verifies the same
//! bytes the way Go's `rsa.SignPKCS1v15(.., crypto.SHA256, ..)` does.

use std::path::{Path, PathBuf};
use std::process::Command;

use ssl_proto::team::{
    AdvantageChoice, ControllerReply, ControllerToTeam, Signature, Team, TeamKey,
    TeamProtocolError, TeamRegistration, TeamToController, TrustedKey, controller_reply,
    controller_to_team, read_message, read_trusted_keys, signed_bytes, team_to_controller,
    write_message,
};

/// A token as the controller makes them (`uuid.NewString()`).
const TOKEN: &str = "0f8fad5b-d9cb-469f-a165-70867728950e";

fn keys() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/team-keys")
}

fn private_key() -> TeamKey {
    TeamKey::read(&keys().join("Test Team.key.pem")).expect("the controller's test key")
}

fn trusted_key() -> TrustedKey {
    read_trusted_keys(&keys())
        .expect("readable")
        .remove("Test Team")
        .expect("named by its file")
}

fn registration() -> TeamRegistration {
    TeamRegistration {
        team_name: "Test Team".to_owned(),
        signature: None,
        team: Some(Team::Yellow as i32),
    }
}

#[test]
fn messages_are_framed_by_a_varint_length() {
    let greeting = ControllerToTeam {
        msg: Some(controller_to_team::Msg::ControllerReply(ControllerReply {
            status_code: Some(controller_reply::StatusCode::Ok as i32),
            reason: None,
            next_token: Some(TOKEN.to_owned()),
            verification: Some(controller_reply::Verification::Verified as i32),
        })),
    };
    let mut wire = Vec::new();
    write_message(&mut wire, &greeting).expect("to memory");
    // The controller's greeting: 2c 0a 2a 08 01 1a 24 <token> 20 01.
    let mut expected = vec![0x2c, 0x0a, 0x2a, 0x08, 0x01, 0x1a, 0x24];
    expected.extend_from_slice(TOKEN.as_bytes());
    expected.extend_from_slice(&[0x20, 0x01]);
    assert_eq!(wire, expected);
    let read: ControllerToTeam =
        read_message(&mut wire.as_slice(), "ControllerToTeam").expect("read");
    assert_eq!(read, greeting);

    // A prefix of two bytes (300 = ac 02).
    let long = TeamRegistration {
        team_name: "x".repeat(297),
        ..TeamRegistration::default()
    };
    let mut wire = Vec::new();
    write_message(&mut wire, &long).expect("to memory");
    assert_eq!(&wire[..2], &[0xac, 0x02]);
    let read: TeamRegistration =
        read_message(&mut wire.as_slice(), "TeamRegistration").expect("read");
    assert_eq!(read.team_name.len(), 297);
}

#[test]
fn bad_frames_are_named_not_panics() {
    // Announces 1 MiB.
    let error = read_message::<ControllerToTeam>(&mut &[0x80, 0x80, 0x40][..], "ControllerToTeam")
        .expect_err("too long");
    assert!(
        matches!(error, TeamProtocolError::TooLong { bytes: 1_048_576 }),
        "{error}"
    );
    // Cut short.
    let error = read_message::<ControllerToTeam>(&mut &[0x05, 0x0a][..], "ControllerToTeam")
        .expect_err("short");
    assert!(matches!(error, TeamProtocolError::Io(_)), "{error}");
    // Eleven continuation bytes.
    let error = read_message::<ControllerToTeam>(&mut &[0xff; 11][..], "ControllerToTeam")
        .expect_err("endless varint");
    assert!(
        matches!(error, TeamProtocolError::Malformed { .. }),
        "{error}"
    );
}

#[test]
fn the_signed_bytes_are_the_controllers() {
    // What the controller hashes: the message with pkcs1v15 present and empty (12 00),
    // fields in number order, the oneof last.
    let mut expected = vec![0x0a, 0x09];
    expected.extend_from_slice(b"Test Team");
    expected.extend_from_slice(&[0x12, 0x28, 0x0a, 0x24]);
    expected.extend_from_slice(TOKEN.as_bytes());
    expected.extend_from_slice(&[0x12, 0x00, 0x18, 0x01]);
    assert_eq!(signed_bytes(&registration(), TOKEN), expected);

    let keeper = TeamToController {
        signature: None,
        msg: Some(team_to_controller::Msg::DesiredKeeper(0)),
    };
    let mut expected = vec![0x0a, 0x28, 0x0a, 0x24];
    expected.extend_from_slice(TOKEN.as_bytes());
    // A set oneof member is written even when zero.
    expected.extend_from_slice(&[0x12, 0x00, 0x10, 0x00]);
    assert_eq!(signed_bytes(&keeper, TOKEN), expected);
}

/// Runs `openssl` with `args`; panics with its output if it fails.
fn openssl(args: &[&str]) -> Vec<u8> {
    let output = Command::new("openssl")
        .args(args)
        .output()
        .expect("openssl runs (installed by .ci/install-test-tools)");
    assert!(
        output.status.success(),
        "openssl {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output.stdout
}

#[test]
fn signatures_are_the_ones_openssl_makes_and_checks() {
    let dir = tempfile::tempdir().expect("temp dir");
    let key = keys().join("Test Team.key.pem");
    let public = keys().join("Test Team.pub.pem");
    let (key, public) = (
        key.to_str().expect("utf-8"),
        public.to_str().expect("utf-8"),
    );
    let requests = [
        TeamToController {
            signature: None,
            msg: Some(team_to_controller::Msg::DesiredKeeper(3)),
        },
        TeamToController {
            signature: None,
            msg: Some(team_to_controller::Msg::AdvantageChoice(
                AdvantageChoice::Continue as i32,
            )),
        },
    ];
    let mut signed_registration = registration();
    private_key().sign(&mut signed_registration, TOKEN);
    let mut cases = vec![(
        signed_bytes(&registration(), TOKEN),
        signed_registration.signature.clone().expect("signed"),
    )];
    for request in requests {
        let mut signed = request.clone();
        private_key().sign(&mut signed, TOKEN);
        cases.push((
            signed_bytes(&request, TOKEN),
            signed.signature.expect("signed"),
        ));
    }
    for (i, (bytes, signature)) in cases.iter().enumerate() {
        assert_eq!(signature.token, TOKEN);
        assert_eq!(signature.pkcs1v15.len(), 256, "RSA-2048");
        let message = dir.path().join(format!("message{i}"));
        let sig = dir.path().join(format!("sig{i}"));
        std::fs::write(&message, bytes).expect("write");
        std::fs::write(&sig, &signature.pkcs1v15).expect("write");
        let (message, sig) = (
            message.to_str().expect("utf-8"),
            sig.to_str().expect("utf-8"),
        );
        // PKCS #1 v1.5 is deterministic: openssl makes the very same bytes...
        let theirs = openssl(&["dgst", "-sha256", "-sign", key, message]);
        assert_eq!(theirs, signature.pkcs1v15, "case {i}");
        // ...and checks ours with the controller's public key.
        let verdict = openssl(&[
            "dgst",
            "-sha256",
            "-verify",
            public,
            "-signature",
            sig,
            message,
        ]);
        assert!(String::from_utf8_lossy(&verdict).contains("Verified OK"));
    }
}

#[test]
fn the_controller_side_checks_token_and_signature() {
    let (key, trusted) = (private_key(), trusted_key());
    let mut request = TeamToController {
        signature: None,
        msg: Some(team_to_controller::Msg::Ping(true)),
    };
    assert_eq!(
        trusted.verify(&request, TOKEN),
        Err("Missing signature".to_owned())
    );
    key.sign(&mut request, TOKEN);
    assert_eq!(trusted.verify(&request, TOKEN), Ok(()));
    // Through the wire and back, still valid.
    let mut wire = Vec::new();
    write_message(&mut wire, &request).expect("to memory");
    let read: TeamToController =
        read_message(&mut wire.as_slice(), "TeamToController").expect("read");
    assert_eq!(trusted.verify(&read, TOKEN), Ok(()));
    // A replayed request (the token rotated) and a changed one are refused.
    let error = trusted
        .verify(&request, "another-token")
        .expect_err("old token");
    assert!(error.contains("invalid token"), "{error}");
    let mut changed = request.clone();
    changed.msg = Some(team_to_controller::Msg::DesiredKeeper(1));
    assert_eq!(
        trusted.verify(&changed, TOKEN),
        Err("Invalid signature".to_owned())
    );
    let mut garbled = request;
    if let Some(Signature { pkcs1v15, .. }) = garbled.signature.as_mut() {
        pkcs1v15.truncate(10);
    }
    assert_eq!(
        trusted.verify(&garbled, TOKEN),
        Err("Invalid signature".to_owned())
    );
}

#[test]
fn bad_keys_are_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("team.key.pem");
    std::fs::write(&path, "-----BEGIN RSA PRIVATE KEY-----\nnonsense\n").expect("write");
    let error = TeamKey::read(&path).expect_err("garbage").to_string();
    assert!(
        error.contains("team.key.pem") && error.contains("RSA PRIVATE KEY"),
        "{error}"
    );
    let error = TeamKey::read(&dir.path().join("missing.pem"))
        .expect_err("missing")
        .to_string();
    assert!(error.contains("missing.pem"), "{error}");
    // The public key is not a private one.
    let error = TeamKey::read(&keys().join("Test Team.pub.pem"))
        .expect_err("public")
        .to_string();
    assert!(error.contains("Test Team.pub.pem"), "{error}");
    std::fs::write(dir.path().join("Broken.pub.pem"), "not a key").expect("write");
    let error = read_trusted_keys(dir.path())
        .expect_err("broken")
        .to_string();
    assert!(
        error.contains("Broken.pub.pem") && error.contains("PUBLIC KEY"),
        "{error}"
    );
}
