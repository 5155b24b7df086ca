//! The built-in game controller's team port over real TCP on 127.0.0.1, spoken to as a
//! team client speaks: greeting, registration, signed requests, and the referee's
//! decisions with the ssl-game-controller's reasons.

use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use field::{Division, Field};
use ipc_types::{AdvantageChoice, RefereeCommand, TeamColor};
use nalgebra::Point2;
use sim::referee::{GameController, RefereeConfig, Sight};
use sim::team_server::{TeamServer, TeamServerConfig};
use ssl_proto::team::{
    self, ControllerReply, ControllerToTeam, Team, TeamKey, TeamRegistration, TeamToController,
    controller_reply::{StatusCode, Verification},
    controller_to_team,
    team_to_controller::Msg,
};

/// The game controller, and a thread that answers the team port every 2 ms.
struct Controller {
    address: SocketAddr,
    referee: Arc<Mutex<GameController>>,
    now_s: Arc<Mutex<f64>>,
    stop: Arc<AtomicBool>,
}

impl Controller {
    fn start(trusted_keys: Option<&Path>) -> Self {
        let config = RefereeConfig {
            yellow_name: "Test Team".to_owned(),
            blue_name: "Basic team".to_owned(),
            bot_substitution_s: 1.0,
            ..RefereeConfig::default()
        };
        let referee = Arc::new(Mutex::new(GameController::new(
            config,
            Field::new(Division::B.field()),
            0,
        )));
        let server = TeamServer::start(
            &TeamServerConfig {
                enabled: true,
                address: "127.0.0.1:0".parse().expect("address"),
                trusted_keys: trusted_keys.map(Path::to_path_buf),
            },
            "Test Team",
            "Basic team",
        )
        .expect("listening");
        let address = server.address();
        let stop = Arc::new(AtomicBool::new(false));
        let (shared, done) = (Arc::clone(&referee), Arc::clone(&stop));
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                let mut referee = shared.lock().expect("referee");
                server.serve(|team, request| referee.request(team, request));
                drop(referee);
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        Self {
            address,
            referee,
            now_s: Arc::new(Mutex::new(0.0)),
            stop,
        }
    }

    /// Plays on, the ball at the centre, until `done` holds of the referee.
    fn advance_until(&self, done: impl Fn(&GameController) -> bool) {
        let mut now = self.now_s.lock().expect("clock");
        let mut referee = self.referee.lock().expect("referee");
        for _ in 0..100_000 {
            if done(&referee) {
                return;
            }
            *now += 1.0 / 60.0;
            referee.update(*now, &Sight::ball_at(Point2::origin()), &[]);
        }
        panic!("the game never got there: {:?}", referee.command());
    }
}

impl Drop for Controller {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn read_reply(stream: &mut TcpStream) -> ControllerReply {
    let message: ControllerToTeam = team::read_message(stream, "ControllerToTeam").expect("reply");
    match message.msg {
        Some(controller_to_team::Msg::ControllerReply(reply)) => reply,
        None => panic!("an empty ControllerToTeam"),
    }
}

fn connect(controller: &Controller) -> (TcpStream, ControllerReply) {
    let mut stream = TcpStream::connect(controller.address).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("timeout");
    let greeting = read_reply(&mut stream);
    (stream, greeting)
}

fn register(stream: &mut TcpStream, name: &str, team: Option<Team>) -> ControllerReply {
    let registration = TeamRegistration {
        team_name: name.to_owned(),
        signature: None,
        team: team.map(|t| t as i32),
    };
    team::write_message(stream, &registration).expect("send");
    read_reply(stream)
}

fn ask(stream: &mut TcpStream, msg: Msg) -> ControllerReply {
    let request = TeamToController {
        signature: None,
        msg: Some(msg),
    };
    team::write_message(stream, &request).expect("send");
    read_reply(stream)
}

fn status(reply: &ControllerReply) -> StatusCode {
    StatusCode::try_from(reply.status_code.unwrap_or_default()).expect("known")
}

#[test]
fn a_team_registers_and_is_answered_as_the_game_controller_answers() {
    let controller = Controller::start(None);
    let (mut stream, greeting) = connect(&controller);
    // The greeting: OK, a token, VERIFIED.
    assert_eq!(status(&greeting), StatusCode::Ok);
    assert_eq!(greeting.next_token.as_ref().map(String::len), Some(36));
    assert_eq!(greeting.verification, Some(Verification::Verified as i32));

    let reply = register(&mut stream, "Test Team", None);
    assert_eq!(status(&reply), StatusCode::Ok, "{reply:?}");
    // No key for the team: unsigned, unverified, no token.
    assert_eq!(reply.verification, Some(Verification::Unverified as i32));
    assert_eq!(reply.next_token, None);

    assert_eq!(status(&ask(&mut stream, Msg::Ping(true))), StatusCode::Ok);
    // The game starts in HALT: a keeper change is granted.
    assert_eq!(
        status(&ask(&mut stream, Msg::DesiredKeeper(3))),
        StatusCode::Ok
    );
    assert_eq!(
        controller
            .referee
            .lock()
            .expect("referee")
            .goalkeeper(TeamColor::Yellow),
        3
    );
    // While a kickoff is prepared or the game runs: rejected, with the reason.
    controller.advance_until(|r| r.command() == RefereeCommand::PrepareKickoffYellow);
    let reply = ask(&mut stream, Msg::DesiredKeeper(4));
    assert_eq!(status(&reply), StatusCode::Rejected);
    assert_eq!(
        reply.reason.as_deref(),
        Some("Can not change keeper while game is running.")
    );
    // The same keeper again is no change, so no rejection.
    assert_eq!(
        status(&ask(&mut stream, Msg::DesiredKeeper(3))),
        StatusCode::Ok
    );
    controller.advance_until(|r| r.command() == RefereeCommand::NormalStart);
    assert_eq!(
        status(&ask(&mut stream, Msg::DesiredKeeper(4))),
        StatusCode::Rejected
    );
    assert_eq!(
        controller
            .referee
            .lock()
            .expect("referee")
            .goalkeeper(TeamColor::Yellow),
        3
    );
    let reply = ask(&mut stream, Msg::DesiredKeeper(16));
    assert_eq!(status(&reply), StatusCode::Rejected);

    // The advantage choice is taken, and falls back to STOP when the team leaves.
    let choice = team::AdvantageChoice::Continue as i32;
    assert_eq!(
        status(&ask(&mut stream, Msg::AdvantageChoice(choice))),
        StatusCode::Ok
    );
    let advantage = || {
        controller
            .referee
            .lock()
            .expect("referee")
            .advantage(TeamColor::Yellow)
    };
    assert_eq!(advantage(), AdvantageChoice::Continue);
    drop(stream);
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while advantage() != AdvantageChoice::Stop {
        assert!(
            std::time::Instant::now() < deadline,
            "choice kept after disconnect"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_substitution_is_granted_at_the_next_stoppage() {
    let controller = Controller::start(None);
    let (mut stream, _) = connect(&controller);
    assert_eq!(
        status(&register(&mut stream, "Test Team", None)),
        StatusCode::Ok
    );
    controller.advance_until(|r| r.command() == RefereeCommand::NormalStart);
    assert_eq!(
        status(&ask(&mut stream, Msg::SubstituteBot(true))),
        StatusCode::Ok
    );
    // Not while the game goes on; at the next stoppage, a HALT for it.
    assert!(
        !controller
            .referee
            .lock()
            .expect("referee")
            .substituting(TeamColor::Yellow)
    );
    controller.advance_until(|r| r.substituting(TeamColor::Yellow));
    controller.advance_until(|r| r.command() == RefereeCommand::Halt);
    let mut frame = bytemuck::Zeroable::zeroed();
    controller
        .referee
        .lock()
        .expect("referee")
        .write(&mut frame);
    let frame: ipc_types::RefereeFrame = frame;
    assert_eq!(frame.yellow.bot_substitution_allowed, 1);
    assert_eq!(frame.yellow.bot_substitutions_left, 4);
    assert_eq!(frame.blue.bot_substitution_allowed, 0);
    assert_eq!(frame.yellow.name(), "Test Team");
    // After its time (1 s here) the game goes on with the restart it waited for.
    controller.advance_until(|r| !r.substituting(TeamColor::Yellow));
    controller.advance_until(|r| r.command() == RefereeCommand::Stop);
}

#[test]
fn registrations_are_refused_with_the_game_controllers_reasons() {
    let controller = Controller::start(None);
    let (mut stream, _) = connect(&controller);
    let reply = register(&mut stream, "Nobody", None);
    assert_eq!(status(&reply), StatusCode::Rejected);
    assert_eq!(
        reply.reason.as_deref(),
        Some("Invalid team name: 'Nobody'. Expecting one of these: [Test Team Basic team]")
    );
    // The controller closes the connection after a refused registration.
    assert!(team::read_message::<ControllerToTeam>(&mut stream, "ControllerToTeam").is_err());

    let (mut first, _) = connect(&controller);
    assert_eq!(
        status(&register(&mut first, "Test Team", None)),
        StatusCode::Ok
    );
    let (mut second, _) = connect(&controller);
    let reply = register(&mut second, "Test Team", None);
    assert_eq!(
        reply.reason.as_deref(),
        Some("Team with given name already registered: YELLOW-Test Team")
    );
    let (mut unknown, _) = connect(&controller);
    let reply = register(&mut unknown, "Basic team", Some(Team::Unknown));
    assert_eq!(reply.reason.as_deref(), Some("Your team is not playing?!"));
}

#[test]
fn a_team_with_a_trusted_key_must_sign_and_its_token_rotates() {
    let keys = Path::new(env!("CARGO_MANIFEST_DIR")).join("../common/ssl-proto/tests/team-keys");
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(
        keys.join("Test Team.pub.pem"),
        dir.path().join("Test Team.pub.pem"),
    )
    .expect("copy the public key");
    let key = TeamKey::read(&keys.join("Test Team.key.pem")).expect("private key");
    let controller = Controller::start(Some(dir.path()));

    // Unsigned: refused.
    let (mut stream, _) = connect(&controller);
    let reply = register(&mut stream, "Test Team", None);
    assert_eq!(reply.reason.as_deref(), Some("Missing signature"));

    let (mut stream, greeting) = connect(&controller);
    let mut token = greeting.next_token.expect("a token");
    let mut registration = TeamRegistration {
        team_name: "Test Team".to_owned(),
        signature: None,
        team: None,
    };
    key.sign(&mut registration, &token);
    team::write_message(&mut stream, &registration).expect("send");
    let reply = read_reply(&mut stream);
    assert_eq!(status(&reply), StatusCode::Ok, "{reply:?}");
    assert_eq!(reply.verification, Some(Verification::Verified as i32));
    let next = reply.next_token.expect("a new token");
    assert_ne!(next, token, "rotated after a verified message");
    token = next;

    let mut request = TeamToController {
        signature: None,
        msg: Some(Msg::DesiredKeeper(2)),
    };
    key.sign(&mut request, &token);
    team::write_message(&mut stream, &request).expect("send");
    let reply = read_reply(&mut stream);
    assert_eq!(status(&reply), StatusCode::Ok, "{reply:?}");
    let next = reply.next_token.expect("a new token");
    // Replayed with the old token: refused, and the token stays.
    team::write_message(&mut stream, &request).expect("send");
    let reply = read_reply(&mut stream);
    assert_eq!(status(&reply), StatusCode::Rejected);
    let reason = reply.reason.expect("reason");
    assert!(
        reason.starts_with("Client YELLOW-Test Team sent an invalid token"),
        "{reason}"
    );
    assert_eq!(reply.next_token.as_deref(), Some(next.as_str()));
}
