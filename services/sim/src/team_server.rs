//! The built-in game controller's team port: the server side of the league's team
//! protocol (`ssl_proto::team`), so whole matches exercise a team client as the
//! ssl-game-controller would answer it (`internal/app/rcon/server_team.go`).
//!
//! Each connection runs on a thread of its own: the greeting with a fresh token, the
//! registration (the name must be one the referee publishes; a team with a trusted key
//! must sign), then one reply a request. What a request changes in the game is decided
//! by the referee on the simulation's thread ([`TeamServer::serve`]), so a request is
//! answered with the game as it stands at that tick.

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam::channel::{self, Receiver, Sender};
use ipc_types::TeamColor;
use serde::{Deserialize, Serialize};
use ssl_proto::team::{
    self, ControllerReply, ControllerToTeam, Signed, Team, TeamRegistration, TeamToController,
    TrustedKey, controller_reply, controller_to_team, team_to_controller,
};

/// Where the team port listens and whom it trusts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeamServerConfig {
    /// Whether the built-in game controller answers teams at all.
    pub enabled: bool,
    /// The address it listens on.
    pub address: SocketAddr,
    /// A directory of `<team name>.pub.pem` keys: a team with a key there must sign
    /// every message (as the game controller's `trusted_keys/team`).
    pub trusted_keys: Option<PathBuf>,
}

impl Default for TeamServerConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            address: SocketAddr::from(([127, 0, 0, 1], team::TEAM_PORT)),
            trusted_keys: None,
        }
    }
}

/// What a registered team asks of the game.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TeamRequest {
    /// A new goalkeeper id.
    DesiredKeeper(i32),
    /// Play on or stop for the opponent's fouls.
    Advantage(ipc_types::AdvantageChoice),
    /// Substitute a robot at the next stoppage (or no longer).
    SubstituteBot(bool),
    /// Is the connection alive?
    Ping,
    /// The team's connection closed.
    Disconnected,
}

/// A request waiting for the referee, and where its answer goes.
struct Pending {
    team: TeamColor,
    request: TeamRequest,
    answer: Option<Sender<Result<(), String>>>,
}

/// How long a connection waits for the simulation to decide a request.
const DECISION_TIMEOUT: Duration = Duration::from_secs(2);

/// How long a connection waits for a registration after its greeting.
const REGISTRATION_TIMEOUT: Duration = Duration::from_secs(10);

/// The team port, listening.
pub struct TeamServer {
    requests: Receiver<Pending>,
    address: SocketAddr,
}

/// What every connection shares: the names it accepts, the keys it trusts, the teams
/// connected.
struct Desk {
    names: [String; 2],
    trusted: BTreeMap<String, TrustedKey>,
    connected: Mutex<BTreeSet<String>>,
    requests: Sender<Pending>,
}

impl TeamServer {
    /// Listens on `config.address` for teams named `yellow` and `blue`.
    pub fn start(config: &TeamServerConfig, yellow: &str, blue: &str) -> io::Result<Self> {
        let trusted = match &config.trusted_keys {
            Some(dir) => team::read_trusted_keys(dir).map_err(io::Error::other)?,
            None => BTreeMap::new(),
        };
        let listener = TcpListener::bind(config.address)?;
        let address = listener.local_addr()?;
        let (sender, requests) = channel::unbounded();
        let desk = Arc::new(Desk {
            names: [yellow.to_owned(), blue.to_owned()],
            trusted,
            connected: Mutex::new(BTreeSet::new()),
            requests: sender,
        });
        std::thread::Builder::new()
            .name("team-server".to_owned())
            .spawn(move || {
                for stream in listener.incoming().flatten() {
                    let desk = Arc::clone(&desk);
                    let spawned = std::thread::Builder::new()
                        .name("team-connection".to_owned())
                        .spawn(move || serve_connection(stream, &desk));
                    if let Err(error) = spawned {
                        tracing::warn!("team port: no thread for a connection: {error}");
                    }
                }
            })?;
        Ok(Self { requests, address })
    }

    /// The address it listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Decides every request that arrived with `decide`, and answers it.
    pub fn serve(&self, mut decide: impl FnMut(TeamColor, TeamRequest) -> Result<(), String>) {
        for pending in self.requests.try_iter() {
            let verdict = decide(pending.team, pending.request);
            if let Some(answer) = pending.answer {
                // The connection may have given up waiting; nothing to answer then.
                let _ = answer.send(verdict);
            }
        }
    }
}

fn color_of(team: Team) -> Option<TeamColor> {
    match team {
        Team::Yellow => Some(TeamColor::Yellow),
        Team::Blue => Some(TeamColor::Blue),
        Team::Unknown => None,
    }
}

fn reply(
    status: controller_reply::StatusCode,
    reason: Option<String>,
    token: &str,
) -> ControllerToTeam {
    let verification = if token.is_empty() {
        controller_reply::Verification::Unverified
    } else {
        controller_reply::Verification::Verified
    };
    ControllerToTeam {
        msg: Some(controller_to_team::Msg::ControllerReply(ControllerReply {
            status_code: Some(status as i32),
            reason,
            next_token: (!token.is_empty()).then(|| token.to_owned()),
            verification: Some(verification as i32),
        })),
    }
}

fn ok(token: &str) -> ControllerToTeam {
    reply(controller_reply::StatusCode::Ok, None, token)
}

fn reject(reason: String, token: &str) -> ControllerToTeam {
    tracing::info!("team port: rejected: {reason}");
    reply(controller_reply::StatusCode::Rejected, Some(reason), token)
}

fn new_token() -> String {
    uuid::Uuid::new_v4().to_string()
}

/// A registered team's connection.
struct Client {
    id: String,
    team: TeamColor,
    key: Option<TrustedKey>,
    /// The token the next message must carry; empty when the team signs nothing.
    token: String,
}

fn serve_connection(mut stream: TcpStream, desk: &Desk) {
    let _ = stream.set_nodelay(true);
    let mut token = new_token();
    if team::write_message(&mut stream, &ok(&token)).is_err() {
        return;
    }
    let _ = stream.set_read_timeout(Some(REGISTRATION_TIMEOUT));
    let client = match register(&mut stream, desk, &mut token) {
        Ok(client) => client,
        Err(reason) => {
            let _ = team::write_message(&mut stream, &reject(reason, &token));
            return;
        }
    };
    let _ = stream.set_read_timeout(None);
    let team = client.team;
    serve_requests(stream, desk, client);
    let _ = desk.requests.send(Pending {
        team,
        request: TeamRequest::Disconnected,
        answer: None,
    });
}

fn register(stream: &mut TcpStream, desk: &Desk, token: &mut String) -> Result<Client, String> {
    let registration: TeamRegistration =
        team::read_message(stream, "TeamRegistration").map_err(|e| e.to_string())?;
    let name = &registration.team_name;
    if !desk.names.contains(name) {
        return Err(format!(
            "Invalid team name: '{name}'. Expecting one of these: [{} {}]",
            desk.names[0], desk.names[1]
        ));
    }
    let team = match registration.team {
        Some(team) => Team::try_from(team).ok().and_then(color_of),
        None if desk.names[0] != desk.names[1] => Some(if desk.names[0] == *name {
            TeamColor::Yellow
        } else {
            TeamColor::Blue
        }),
        None => {
            return Err(
                "No team specified and both teams have the same name. Specify the team (-color)."
                    .to_owned(),
            );
        }
    };
    let Some(team) = team else {
        return Err("Your team is not playing?!".to_owned());
    };
    let id = format!("{}-{name}", team.to_string().to_uppercase());
    let key = desk.trusted.get(name).cloned();
    match &key {
        Some(key) => {
            key.verify(&registration, token)?;
            *token = new_token();
        }
        None => token.clear(),
    }
    let mut connected = desk.connected.lock().unwrap_or_else(|e| e.into_inner());
    if !connected.insert(id.clone()) {
        return Err(format!("Team with given name already registered: {id}"));
    }
    drop(connected);
    team::write_message(stream, &ok(token)).map_err(|e| e.to_string())?;
    Ok(Client {
        id,
        team,
        key,
        token: token.clone(),
    })
}

fn serve_requests(mut stream: TcpStream, desk: &Desk, mut client: Client) {
    loop {
        let request: TeamToController = match team::read_message(&mut stream, "TeamToController") {
            Ok(request) => request,
            // A message that does not decode gets no answer, as the game controller's.
            Err(team::TeamProtocolError::Malformed { .. }) => continue,
            Err(_) => break,
        };
        let verdict = verify(&mut client, &request).and_then(|()| decide(desk, &client, &request));
        let answer = match verdict {
            Ok(()) => ok(&client.token),
            Err(reason) => reject(reason, &client.token),
        };
        if team::write_message(&mut stream, &answer).is_err() {
            break;
        }
    }
    let mut connected = desk.connected.lock().unwrap_or_else(|e| e.into_inner());
    connected.remove(&client.id);
}

/// Checks a keyed team's signature; the token rotates only when it holds.
fn verify<M: Signed + Clone>(client: &mut Client, message: &M) -> Result<(), String> {
    let Some(key) = &client.key else {
        return Ok(());
    };
    key.verify(message, &client.token)
        .map_err(|reason| format!("Client {} {reason}", client.id))?;
    client.token = new_token();
    Ok(())
}

fn decide(desk: &Desk, client: &Client, request: &TeamToController) -> Result<(), String> {
    use team_to_controller::Msg;
    let request = match request.msg {
        Some(Msg::DesiredKeeper(id)) => TeamRequest::DesiredKeeper(id),
        Some(Msg::AdvantageChoice(choice)) => {
            TeamRequest::Advantage(if choice == team::AdvantageChoice::Continue as i32 {
                ipc_types::AdvantageChoice::Continue
            } else {
                ipc_types::AdvantageChoice::Stop
            })
        }
        Some(Msg::SubstituteBot(substitute)) => TeamRequest::SubstituteBot(substitute),
        Some(Msg::Ping(_)) | None => TeamRequest::Ping,
    };
    if request == TeamRequest::Ping {
        return Ok(());
    }
    let (answer, verdict) = channel::bounded(1);
    desk.requests
        .send(Pending {
            team: client.team,
            request,
            answer: Some(answer),
        })
        .map_err(|_| "The game controller stopped.".to_owned())?;
    verdict
        .recv_timeout(DECISION_TIMEOUT)
        .unwrap_or_else(|_| Err("The game controller did not decide in time.".to_owned()))
}
