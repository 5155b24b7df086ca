//! The team client's connection against the built-in game controller's team port, over
//! real TCP on 127.0.0.1: registration plain and signed (the game controller's test
//! keys), keeper requests granted and refused, and a controller that is not there.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use field::{Division, Field};
use ipc_types::{RefereeCommand, TeamColor, TeamVerification};
use nalgebra::Point2;
use sim::referee::{GameController, RefereeConfig};
use sim::team_server::{TeamServer, TeamServerConfig};
use ssl_proto::team::TeamKey;
use team_client::{ConnectionSettings, LinkEvent, Request, TeamConnection};

/// Plays on (the ball still at the centre) until `done` holds of the referee.
fn advance(referee: &Mutex<GameController>, done: impl Fn(&GameController) -> bool) {
    let mut referee = referee.lock().expect("referee");
    let mut now = 0.0;
    while !done(&referee) {
        now += 1.0 / 60.0;
        assert!(now < 3600.0, "never got there: {:?}", referee.command());
        referee.update(now, &sim::referee::Sight::ball_at(Point2::origin()), &[]);
    }
}

fn keys() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../common/ssl-proto/tests/team-keys")
}

/// The built-in game controller for "Test Team" (yellow), answered every 2 ms.
struct Controller {
    address: SocketAddr,
    referee: Arc<Mutex<GameController>>,
    stop: Arc<AtomicBool>,
}

impl Controller {
    fn start(trusted_keys: Option<&Path>) -> Self {
        let config = RefereeConfig {
            yellow_name: "Test Team".to_owned(),
            blue_name: "Basic team".to_owned(),
            ..RefereeConfig::default()
        };
        let field = Field::new(Division::B.field());
        let referee = Arc::new(Mutex::new(GameController::new(config, field, 0)));
        let server_config = TeamServerConfig {
            enabled: true,
            address: "127.0.0.1:0".parse().expect("address"),
            trusted_keys: trusted_keys.map(Path::to_path_buf),
        };
        let server =
            TeamServer::start(&server_config, "Test Team", "Basic team").expect("listening");
        let address = server.address();
        let stop = Arc::new(AtomicBool::new(false));
        let (shared, done) = (Arc::clone(&referee), Arc::clone(&stop));
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                if let Ok(mut referee) = shared.lock() {
                    server.serve(|team, request| referee.request(team, request));
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        Self {
            address,
            referee,
            stop,
        }
    }
}

impl Drop for Controller {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn settings(address: String) -> ConnectionSettings {
    ConnectionSettings {
        address,
        connect_timeout: Duration::from_millis(500),
        reply_timeout: Duration::from_millis(2000),
        ping_interval: Duration::from_millis(50),
        reconnect_min: Duration::from_millis(20),
        reconnect_max: Duration::from_millis(80),
    }
}

/// Waits (at most 10 s) for an event `wanted` accepts, and returns it.
fn wait_for(connection: &TeamConnection, wanted: impl Fn(&LinkEvent) -> bool) -> LinkEvent {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(event) = connection.events().into_iter().find(|e| wanted(e)) {
            return event;
        }
        assert!(Instant::now() < deadline, "no such event");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn replied(event: &LinkEvent) -> bool {
    matches!(event, LinkEvent::Replied { .. })
}

#[test]
fn the_client_registers_and_its_keeper_is_granted_or_refused() {
    let controller = Controller::start(None);
    let connection = TeamConnection::spawn(
        settings(controller.address.to_string()),
        "Test Team".to_owned(),
        None,
        None,
    )
    .expect("thread");
    let registered = wait_for(&connection, |e| matches!(e, LinkEvent::Registered(_)));
    assert_eq!(
        registered,
        LinkEvent::Registered(TeamVerification::Unverified)
    );
    // Pings keep the connection alive meanwhile.
    std::thread::sleep(Duration::from_millis(200));
    connection.send(Request::DesiredKeeper(2));
    let event = wait_for(&connection, replied);
    assert_eq!(
        event,
        LinkEvent::Replied {
            request: Request::DesiredKeeper(2),
            outcome: Ok(())
        }
    );
    let keeper =
        |r: &Mutex<GameController>| r.lock().expect("referee").goalkeeper(TeamColor::Yellow);
    assert_eq!(keeper(&controller.referee), 2);

    advance(&controller.referee, |r| {
        r.command() == RefereeCommand::NormalStart
    });
    connection.send(Request::DesiredKeeper(3));
    let event = wait_for(&connection, replied);
    assert_eq!(
        event,
        LinkEvent::Replied {
            request: Request::DesiredKeeper(3),
            outcome: Err("Can not change keeper while game is running.".to_owned())
        }
    );
    assert_eq!(keeper(&controller.referee), 2);
}

#[test]
fn a_signed_client_is_verified_and_stays_in_step_with_the_tokens() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(
        keys().join("Test Team.pub.pem"),
        dir.path().join("Test Team.pub.pem"),
    )
    .expect("copy");
    let controller = Controller::start(Some(dir.path()));
    let key = TeamKey::read(&keys().join("Test Team.key.pem")).expect("key");
    let connection = TeamConnection::spawn(
        settings(controller.address.to_string()),
        "Test Team".to_owned(),
        None,
        Some(key),
    )
    .expect("thread");
    let registered = wait_for(&connection, |e| matches!(e, LinkEvent::Registered(_)));
    assert_eq!(
        registered,
        LinkEvent::Registered(TeamVerification::Verified)
    );
    // Several signed pings pass (each with the token of the reply before), then a
    // signed request is granted.
    std::thread::sleep(Duration::from_millis(300));
    connection.send(Request::Advantage(ipc_types::AdvantageChoice::Continue));
    let event = wait_for(&connection, replied);
    assert!(
        matches!(
            &event,
            LinkEvent::Replied {
                outcome: Ok(()),
                ..
            }
        ),
        "{event:?}"
    );
}

#[test]
fn a_controller_that_is_not_there_is_retried_and_never_blocks() {
    // A port nobody listens on: bind one, then free it.
    let address = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port");
    let connection = TeamConnection::spawn(
        settings(address.to_string()),
        "Test Team".to_owned(),
        None,
        None,
    )
    .expect("thread");
    let started = Instant::now();
    for _ in 0..100 {
        connection.send(Request::DesiredKeeper(1));
    }
    assert!(
        started.elapsed() < Duration::from_millis(100),
        "sending blocked"
    );
    let mut failures = 0;
    while failures < 3 {
        if let LinkEvent::Failed(reason) =
            wait_for(&connection, |e| matches!(e, LinkEvent::Failed(_)))
        {
            assert!(reason.contains(&address.to_string()), "{reason}");
            failures += 1;
        }
    }
    let connection = TeamConnection::spawn(
        settings("no-such-host.invalid:10008".to_owned()),
        "Test Team".to_owned(),
        None,
        None,
    )
    .expect("thread");
    let event = wait_for(&connection, |e| matches!(e, LinkEvent::Failed(_)));
    assert!(
        matches!(&event, LinkEvent::Failed(reason) if reason.contains("no-such-host.invalid")),
        "{event:?}"
    );
}
