//! Generates the Rust types for the league's .proto files.
//!
//! protox parses the files in pure Rust (no system `protoc`) into a
//! `FileDescriptorSet`, which prost-build turns into one `<package>.rs` per
//! proto package in `OUT_DIR`.

use std::error::Error;

const PROTO_DIR: &str = "proto";

const PROTO_FILES: &[&str] = &[
    "ssl_vision_detection.proto",
    "ssl_vision_geometry.proto",
    "ssl_vision_wrapper.proto",
    "ssl_gc_referee_message.proto",
    "grSim_Packet.proto",
    "ssl_simulation_robot_control.proto",
    "ssl_simulation_robot_feedback.proto",
    "grSim_Robotstatus.proto",
    "ssl_vision_tracked.proto",
    "ssl_gc_rcon_team.proto",
];

fn main() -> Result<(), Box<dyn Error>> {
    println!("cargo:rerun-if-changed={PROTO_DIR}");
    for file in PROTO_FILES {
        println!("cargo:rerun-if-changed={PROTO_DIR}/{file}");
    }
    let fds = protox::compile(PROTO_FILES, [PROTO_DIR])?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}
