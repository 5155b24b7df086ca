//! What the radio's tests share.

use ipc_types::TeamColor;
use radio::{BaseStationConfig, OutputKind, RadioConfig, RadioLink};

/// A base station on a pseudo-terminal: the test holds the controller side (in raw
/// mode, so bytes pass untranslated), the link the device side.
pub fn serial_base_station() -> (nix::pty::OpenptyResult, RadioLink) {
    let pty = nix::pty::openpty(None, None).expect("a pseudo-terminal");
    let path = nix::unistd::ttyname(&pty.slave).expect("its device path");
    let mut termios = nix::sys::termios::tcgetattr(&pty.master).expect("termios");
    nix::sys::termios::cfmakeraw(&mut termios);
    nix::sys::termios::tcsetattr(&pty.master, nix::sys::termios::SetArg::TCSANOW, &termios)
        .expect("raw mode");
    let config = RadioConfig {
        output: OutputKind::BaseStation,
        base_station: BaseStationConfig {
            serial_port: Some(path),
            ..BaseStationConfig::default()
        },
        ..RadioConfig::default()
    };
    let link = RadioLink::open(&config, TeamColor::Blue).expect("serial link");
    (pty, link)
}
