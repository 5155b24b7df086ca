//! The game controller's team protocol (TCP port 10008), both sides: the framing, the
//! signatures and the keys, as the ssl-game-controller writes and checks them
//! (`internal/app/sslconn/sslconn.go`, `internal/app/rcon/server.go`,
//! `pkg/client/client.go`).
//!
//! Every message in both directions is its protobuf bytes preceded by their length as
//! an unsigned varint. A signed message carries `Signature { token, pkcs1v15 }`: the
//! token of the controller's last reply, and the RSASSA-PKCS1-v1_5 (SHA-256) signature
//! of the whole message encoded with `pkcs1v15` empty.

use std::io::{self, Read, Write};
use std::path::Path;

use prost::Message;
use rsa::pkcs1::DecodeRsaPrivateKey;
use rsa::pkcs1v15::{Signature as RsaSignature, SigningKey, VerifyingKey};
use rsa::pkcs8::DecodePublicKey;
use rsa::signature::{SignatureEncoding, Signer, Verifier};
use rsa::{RsaPrivateKey, RsaPublicKey};
use sha2::Sha256;

pub use crate::rcon::{
    AdvantageChoice, ControllerReply, ControllerToTeam, Signature, Team, TeamRegistration,
    TeamToController, controller_reply, controller_to_team, team_to_controller,
};

/// The controller's team port.
pub const TEAM_PORT: u16 = 10008;

/// The longest message taken (the controller sets no limit; real ones are under 1 KiB).
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// What went wrong on a team connection.
#[derive(Debug, thiserror::Error)]
pub enum TeamProtocolError {
    /// The connection failed or closed.
    #[error("connection: {0}")]
    Io(#[from] io::Error),
    /// A length prefix beyond [`MAX_MESSAGE_BYTES`].
    #[error("message of {bytes} bytes exceeds the {MAX_MESSAGE_BYTES} taken")]
    TooLong {
        /// The length announced.
        bytes: u64,
    },
    /// Not the message expected.
    #[error("malformed {message}: {source}")]
    Malformed {
        /// The message expected.
        message: &'static str,
        /// What prost said.
        source: prost::DecodeError,
    },
    /// A key file that could not be read or is not the kind expected.
    #[error("key {path}: {reason}")]
    Key {
        /// The file.
        path: String,
        /// What was wrong.
        reason: String,
    },
    /// Signing failed.
    #[error("signing: {0}")]
    Signing(String),
}

/// Writes `message`, length-delimited, in one write.
pub fn write_message(stream: &mut impl Write, message: &impl Message) -> io::Result<()> {
    stream.write_all(&message.encode_length_delimited_to_vec())?;
    stream.flush()
}

/// Reads one length-delimited message from a blocking stream (a read timeout on the
/// stream bounds the wait).
pub fn read_message<M: Message + Default>(
    stream: &mut impl Read,
    name: &'static str,
) -> Result<M, TeamProtocolError> {
    // The prefix ends at the first byte without its high bit (at most ten bytes).
    let mut prefix = Vec::with_capacity(10);
    loop {
        let mut byte = [0u8];
        stream.read_exact(&mut byte)?;
        prefix.push(byte[0]);
        if byte[0] & 0x80 == 0 || prefix.len() == 10 {
            break;
        }
    }
    let malformed = |source| TeamProtocolError::Malformed {
        message: name,
        source,
    };
    let length = prost::decode_length_delimiter(prefix.as_slice()).map_err(malformed)?;
    if length > MAX_MESSAGE_BYTES {
        return Err(TeamProtocolError::TooLong {
            bytes: length as u64,
        });
    }
    let mut bytes = vec![0; length];
    stream.read_exact(&mut bytes)?;
    M::decode(bytes.as_slice()).map_err(malformed)
}

/// A message that carries a [`Signature`].
pub trait Signed: Message + Sized {
    /// The signature, if any.
    fn signature(&self) -> Option<&Signature>;
    /// Sets or clears the signature.
    fn set_signature(&mut self, signature: Option<Signature>);
}

impl Signed for TeamRegistration {
    fn signature(&self) -> Option<&Signature> {
        self.signature.as_ref()
    }
    fn set_signature(&mut self, signature: Option<Signature>) {
        self.signature = signature;
    }
}

impl Signed for TeamToController {
    fn signature(&self) -> Option<&Signature> {
        self.signature.as_ref()
    }
    fn set_signature(&mut self, signature: Option<Signature>) {
        self.signature = signature;
    }
}

/// The bytes a signature covers: `message` encoded with its signature's `pkcs1v15`
/// empty and `token` as the token.
pub fn signed_bytes<M: Signed + Clone>(message: &M, token: &str) -> Vec<u8> {
    let mut unsigned = message.clone();
    unsigned.set_signature(Some(Signature {
        token: token.to_owned(),
        pkcs1v15: Vec::new(),
    }));
    unsigned.encode_to_vec()
}

/// A team's private key: PKCS #1 PEM (`-----BEGIN RSA PRIVATE KEY-----`), as the game
/// controller's `tools/genKey.sh` writes it and its team client reads it.
#[derive(Clone, Debug)]
pub struct TeamKey {
    signing: SigningKey<Sha256>,
}

impl TeamKey {
    /// Reads the key in `path`.
    pub fn read(path: &Path) -> Result<Self, TeamProtocolError> {
        let error = |reason: String| TeamProtocolError::Key {
            path: path.display().to_string(),
            reason,
        };
        let pem = std::fs::read_to_string(path).map_err(|e| error(e.to_string()))?;
        Self::from_pem(&pem).map_err(error)
    }

    /// The key in `pem`.
    pub fn from_pem(pem: &str) -> Result<Self, String> {
        let key = RsaPrivateKey::from_pkcs1_pem(pem)
            .map_err(|e| format!("not a PKCS #1 RSA private key (RSA PRIVATE KEY): {e}"))?;
        Ok(Self {
            signing: SigningKey::new(key),
        })
    }

    /// Signs `message` for the reply that gave `token`.
    pub fn sign<M: Signed + Clone>(&self, message: &mut M, token: &str) {
        let signature: RsaSignature = self.signing.sign(&signed_bytes(message, token));
        message.set_signature(Some(Signature {
            token: token.to_owned(),
            pkcs1v15: signature.to_vec(),
        }));
    }
}

/// A team's public key as the controller trusts it: SPKI PEM (`-----BEGIN PUBLIC
/// KEY-----`), in a file named `<team name>.pub.pem`.
#[derive(Clone, Debug)]
pub struct TrustedKey {
    verifying: VerifyingKey<Sha256>,
}

impl TrustedKey {
    /// The key in `pem`.
    pub fn from_pem(pem: &str) -> Result<Self, String> {
        let key = RsaPublicKey::from_public_key_pem(pem)
            .map_err(|e| format!("not an RSA public key (PUBLIC KEY): {e}"))?;
        Ok(Self {
            verifying: VerifyingKey::new(key),
        })
    }

    /// Checks `message`'s signature against `token`, with the controller's reasons:
    /// `Missing signature`, an invalid token, `Invalid signature`.
    pub fn verify<M: Signed + Clone>(&self, message: &M, token: &str) -> Result<(), String> {
        let Some(signature) = message.signature() else {
            return Err("Missing signature".to_owned());
        };
        if signature.token != token {
            return Err(format!(
                "sent an invalid token: {} != {token}",
                signature.token
            ));
        }
        let valid = RsaSignature::try_from(signature.pkcs1v15.as_slice()).is_ok_and(|sig| {
            self.verifying
                .verify(&signed_bytes(message, token), &sig)
                .is_ok()
        });
        if valid {
            Ok(())
        } else {
            Err("Invalid signature".to_owned())
        }
    }
}

/// The trusted keys in `dir`: every `<team name>.pub.pem`, by team name.
pub fn read_trusted_keys(
    dir: &Path,
) -> Result<std::collections::BTreeMap<String, TrustedKey>, TeamProtocolError> {
    let error = |path: &Path, reason: String| TeamProtocolError::Key {
        path: path.display().to_string(),
        reason,
    };
    let mut keys = std::collections::BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(|e| error(dir, e.to_string()))? {
        let path = entry.map_err(|e| error(dir, e.to_string()))?.path();
        let Some(name) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".pub.pem"))
        else {
            continue;
        };
        let pem = std::fs::read_to_string(&path).map_err(|e| error(&path, e.to_string()))?;
        let key = TrustedKey::from_pem(&pem).map_err(|reason| error(&path, reason))?;
        keys.insert(name.to_owned(), key);
    }
    Ok(keys)
}
