//! Tracker: detections to the filtered world in our frame, predicted forward by the
//! system latency (Kalman filters per robot and for the ball; the league's vision and
//! referee packets as alternative inputs).
//!
//! Not implemented yet: the stage forwards each detection frame's header in an empty
//! `WorldFrame` stamped with our colour.
