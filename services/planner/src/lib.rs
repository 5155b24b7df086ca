//! Planner: each robot's task to a collision-free path and the path to a drive command
//! (paper sections 4 and 5: ERRT with a KD-tree, waypoint cache, angle of approach,
//! omnidirectional drive control).
//!
//! Not implemented yet: the stage forwards each task frame's header in an empty
//! `CommandFrame` (no robot is commanded) and an empty `DebugFrame`.
