//! Vision: camera pixels to detections of the ball and both teams' robots (paper
//! section 3: an MLP colour classifier baked into a lookup table, run-length blobs with
//! union-find, butterfly pattern reasoning).
//!
//! Not implemented yet: the stage checks each camera frame's layout and forwards its
//! header in an empty `DetectionFrame`.
