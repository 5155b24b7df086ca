//! The connection to the game controller, on its own thread: connect, register, then
//! one request at a time, each answered before the next (as the controller's own team
//! client does), a ping when there is nothing to ask; on any failure, a backoff that
//! doubles up to its maximum and starts over once a registration succeeds.

use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use crossbeam::channel::{self, Receiver, RecvTimeoutError, Sender};
use ipc_types::{AdvantageChoice, TeamVerification};
use ssl_proto::team::{
    self, ControllerReply, ControllerToTeam, Team, TeamKey, TeamRegistration, TeamToController,
    controller_reply, controller_to_team, team_to_controller,
};

/// Where the controller is and how patient to be with it.
#[derive(Clone, Debug)]
pub struct ConnectionSettings {
    /// `host:port`.
    pub address: String,
    /// Longest connection attempt.
    pub connect_timeout: Duration,
    /// Longest wait for a reply.
    pub reply_timeout: Duration,
    /// A ping after this long without a request.
    pub ping_interval: Duration,
    /// First wait before reconnecting.
    pub reconnect_min: Duration,
    /// Longest wait before reconnecting.
    pub reconnect_max: Duration,
}

/// Something to ask of the controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    /// Our goalkeeper, by robot id.
    DesiredKeeper(u32),
    /// Play on or stop for the opponent's fouls.
    Advantage(AdvantageChoice),
    /// Substitute a robot at the next stoppage (or no longer).
    SubstituteBot(bool),
}

/// What happened on the connection.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkEvent {
    /// Opening the connection.
    Connecting,
    /// Connected, registering.
    Registering,
    /// Registered; requests are answered from now on.
    Registered(TeamVerification),
    /// The controller answered `request`: granted, or refused with its reason.
    Replied {
        /// What was asked.
        request: Request,
        /// Its outcome.
        outcome: Result<(), String>,
    },
    /// The connection failed or closed (why); a new attempt follows the backoff.
    Failed(String),
}

/// The connection thread's handle: requests go in, events come out. Dropping it ends
/// the thread at its next wake-up.
pub struct TeamConnection {
    requests: Sender<Request>,
    events: Receiver<LinkEvent>,
}

impl TeamConnection {
    /// Starts connecting to the controller as `team_name` (`team`: the colour to claim
    /// when both teams have our name), signing with `key` if given.
    pub fn spawn(
        settings: ConnectionSettings,
        team_name: String,
        team: Option<Team>,
        key: Option<TeamKey>,
    ) -> std::io::Result<Self> {
        let (requests, queue) = channel::unbounded();
        let (report, events) = channel::unbounded();
        let session = Session {
            who: Registration {
                settings,
                team_name,
                team,
                key,
            },
            queue,
            report,
        };
        std::thread::Builder::new()
            .name("team-connection".to_owned())
            .spawn(move || session.run())?;
        Ok(Self { requests, events })
    }

    /// Queues `request`; it is sent once registered (requests queued while no
    /// connection stands are dropped: the stage asks again after each registration).
    pub fn send(&self, request: Request) {
        // The thread only ends when this handle drops.
        let _ = self.requests.send(request);
    }

    /// Events since the last call.
    pub fn events(&self) -> Vec<LinkEvent> {
        self.events.try_iter().collect()
    }
}

struct Session {
    who: Registration,
    queue: Receiver<Request>,
    report: Sender<LinkEvent>,
}

/// Why a session ended.
enum End {
    /// The stage dropped its handle.
    Closed,
    /// The connection failed; the bool says whether it had registered.
    Failed(String, bool),
}

impl Session {
    fn run(self) {
        let mut backoff = self.who.settings.reconnect_min;
        loop {
            if self.report.send(LinkEvent::Connecting).is_err() {
                return;
            }
            let (reason, registered) = match self.session() {
                End::Closed => return,
                End::Failed(reason, registered) => (reason, registered),
            };
            if registered {
                backoff = self.who.settings.reconnect_min;
            }
            if self.report.send(LinkEvent::Failed(reason)).is_err() {
                return;
            }
            // Requests made while disconnected are stale by the next registration.
            match self.queue.recv_timeout(backoff) {
                Err(RecvTimeoutError::Disconnected) => return,
                Ok(_) | Err(RecvTimeoutError::Timeout) => {}
            }
            while self.queue.try_recv().is_ok() {}
            backoff = (backoff * 2).min(self.who.settings.reconnect_max);
        }
    }

    fn session(&self) -> End {
        let registering = || {
            let _ = self.report.send(LinkEvent::Registering);
        };
        let (mut stream, mut token, verification) = match self.who.register(registering) {
            Ok(registered) => registered,
            Err(reason) => return End::Failed(reason, false),
        };
        if self
            .report
            .send(LinkEvent::Registered(verification))
            .is_err()
        {
            return End::Closed;
        }
        loop {
            let request = match self.queue.recv_timeout(self.who.settings.ping_interval) {
                Ok(request) => Some(request),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => return End::Closed,
            };
            let mut message = TeamToController {
                signature: None,
                msg: Some(match request {
                    Some(Request::DesiredKeeper(id)) => {
                        team_to_controller::Msg::DesiredKeeper(id as i32)
                    }
                    Some(Request::Advantage(choice)) => {
                        team_to_controller::Msg::AdvantageChoice(match choice {
                            AdvantageChoice::Stop => team::AdvantageChoice::Stop as i32,
                            AdvantageChoice::Continue => team::AdvantageChoice::Continue as i32,
                        })
                    }
                    Some(Request::SubstituteBot(substitute)) => {
                        team_to_controller::Msg::SubstituteBot(substitute)
                    }
                    None => team_to_controller::Msg::Ping(true),
                }),
            };
            if let Some(key) = &self.who.key {
                key.sign(&mut message, &token);
            }
            let reply = match send(&mut stream, &message) {
                Ok(reply) => reply,
                Err(reason) => return End::Failed(reason, true),
            };
            // The token of every reply, granted or not, signs the next message.
            token = reply.next_token.clone().unwrap_or_default();
            let outcome = outcome(&reply);
            match request {
                Some(request) => {
                    let event = LinkEvent::Replied { request, outcome };
                    if self.report.send(event).is_err() {
                        return End::Closed;
                    }
                }
                None => {
                    if let Err(reason) = outcome {
                        return End::Failed(format!("ping refused: {reason}"), true);
                    }
                }
            }
        }
    }
}

/// Who registers where: enough to open a connection and register once.
#[derive(Clone)]
pub struct Registration {
    /// Where, and how patiently.
    pub settings: ConnectionSettings,
    /// Our name, exactly as the controller publishes it.
    pub team_name: String,
    /// The colour to claim when both teams have our name.
    pub team: Option<Team>,
    /// Our key, to sign with.
    pub key: Option<TeamKey>,
}

impl Registration {
    /// Connects and registers: the stream, the token for the next message, and
    /// whether the controller verifies us; `registering` is called once connected.
    pub fn register(
        &self,
        registering: impl FnOnce(),
    ) -> Result<(TcpStream, String, TeamVerification), String> {
        let mut stream = self.connect()?;
        let greeting =
            read_reply(&mut stream).map_err(|reason| format!("no greeting: {reason}"))?;
        registering();
        let token = greeting.next_token.unwrap_or_default();
        let mut registration = TeamRegistration {
            team_name: self.team_name.clone(),
            signature: None,
            team: self.team.map(|t| t as i32),
        };
        if let Some(key) = &self.key {
            if token.is_empty() {
                return Err("the controller sent no token to sign with".to_owned());
            }
            key.sign(&mut registration, &token);
        }
        let reply =
            send(&mut stream, &registration).map_err(|reason| format!("registration: {reason}"))?;
        outcome(&reply).map_err(|reason| format!("registration refused: {reason}"))?;
        let verification = match reply
            .verification
            .and_then(|v| controller_reply::Verification::try_from(v).ok())
        {
            Some(controller_reply::Verification::Verified) => TeamVerification::Verified,
            Some(controller_reply::Verification::Unverified) => TeamVerification::Unverified,
            _ => TeamVerification::Unknown,
        };
        Ok((stream, reply.next_token.unwrap_or_default(), verification))
    }

    fn connect(&self) -> Result<TcpStream, String> {
        let address = &self.settings.address;
        let addresses: Vec<_> = address
            .to_socket_addrs()
            .map_err(|e| format!("{address}: {e}"))?
            .collect();
        let mut last = format!("{address}: no address");
        for candidate in addresses {
            match TcpStream::connect_timeout(&candidate, self.settings.connect_timeout) {
                Ok(stream) => {
                    stream
                        .set_read_timeout(Some(self.settings.reply_timeout))
                        .and_then(|()| stream.set_nodelay(true))
                        .map_err(|e| format!("{address}: {e}"))?;
                    return Ok(stream);
                }
                Err(error) => last = format!("{address}: {error}"),
            }
        }
        Err(last)
    }
}

fn read_reply(stream: &mut TcpStream) -> Result<ControllerReply, String> {
    let message: ControllerToTeam =
        team::read_message(stream, "ControllerToTeam").map_err(|e| e.to_string())?;
    match message.msg {
        Some(controller_to_team::Msg::ControllerReply(reply)) => Ok(reply),
        None => Err("an empty ControllerToTeam".to_owned()),
    }
}

fn send(
    stream: &mut TcpStream,
    message: &impl ssl_proto::Message,
) -> Result<ControllerReply, String> {
    team::write_message(stream, message).map_err(|e| e.to_string())?;
    read_reply(stream)
}

/// A reply as granted or refused with its reason.
fn outcome(reply: &ControllerReply) -> Result<(), String> {
    match reply
        .status_code
        .and_then(|code| controller_reply::StatusCode::try_from(code).ok())
    {
        Some(controller_reply::StatusCode::Ok) => Ok(()),
        _ => Err(reply
            .reason
            .clone()
            .unwrap_or_else(|| "refused without a reason".to_owned())),
    }
}
