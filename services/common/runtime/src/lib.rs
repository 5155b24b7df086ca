//! The loop every stage process runs: the stack's only IPC code.
//!
//! A stage is a thin adapter around an algorithm library: it declares its inputs and
//! outputs as [`topics`], wakes on an iceoryx2 event when its trigger topic has a new
//! frame (or on a timer), handles the newest frame and publishes the result in place in
//! shared memory. The runtime does the rest the same way for every stage: the node under
//! the stack's [`Prefix`], its own configuration section read and checked (and
//! `--check-config FILE` answered), blocking on a WaitSet instead of polling, counting
//! skipped frames, recording processing time and age in hdrhistograms, a stats heartbeat
//! about once a second whether or not input arrives, and a clean exit on SIGTERM or
//! SIGINT. What is not IPC (configuration, clock, stats) is the `stack` crate's.

mod handover;
pub mod ipc;
mod ports;
mod stage;
pub mod standby;
pub mod topics;

pub use ipc::Prefix;
pub use ports::{Input, Output, open_listener};
pub use stage::{
    Context, Descriptor, Handler, Stage, StageArgs, Wake, init_logging, init_logging_with,
    run_stage, run_stage_without_section,
};
pub use topics::Topic;
