//! The loop every stage process runs, and what the supervisor shares with it.
//!
//! A stage is a thin adapter around an algorithm library: it declares its inputs and
//! outputs as [`topics`], wakes on an iceoryx2 event when its trigger topic has a new
//! frame (or on a timer), handles the newest frame and publishes the result in place in
//! shared memory. The runtime does the rest the same way for every stage: the node under
//! the stack's [`Prefix`], blocking on a WaitSet instead of polling, counting skipped
//! frames, recording processing time and age in hdrhistograms, a stats heartbeat about
//! once a second whether or not input arrives, and a clean exit on SIGTERM or SIGINT.

pub mod ipc;
mod ports;
mod stage;
pub mod topics;

pub use ipc::Prefix;
pub use ports::{Input, Output, open_listener};
pub use stage::{
    Context, Handler, Stage, StageArgs, Wake, init_logging, init_logging_with, run_stage,
    run_stage_without_section,
};
pub use topics::Topic;
