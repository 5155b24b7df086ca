//! sim-camera
