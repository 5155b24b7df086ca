//! The live field viewer: one more stage of the pipeline that subscribes read-only to
//! the world, tasks, plans, referee, geometry and stats topics and serves a web page
//! (embedded in the binary, no CDN) with a WebSocket and a server-sent-events stream.
//!
//! The stage thread never waits on a browser: it encodes a frame once (only while a
//! client is connected) and offers it to every client's bounded queue, dropping that
//! client's oldest frame when the queue is full. Each client has its own writer thread,
//! its own rate (`?hz=`), and a write timeout after which it is disconnected.

pub mod config;
pub mod encode;
pub mod hosts;
pub mod hub;
pub mod server;

pub use config::{DEFAULT_PORT, ViewerConfig};
pub use hub::{Hub, Kind};
