//! Radio: robot commands out to the built-in simulator, grSim, the league's simulation
//! protocol or a serial base station, under the safety limits; where end-to-end latency
//! is measured.
//!
//! Not implemented yet: the stage forwards each command frame to the simulator as a
//! `RadioFrame` and marks the camera frame's end-to-end latency. No clamping, no
//! watchdog, no network outputs.
