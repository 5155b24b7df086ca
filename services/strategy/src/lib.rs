//! Strategy: the world and the referee to a task for every robot of our team (paper
//! section 6: Primitives, Skills and Roles; AimToGoal; DeltaDefense; pass selection).
//!
//! Not implemented yet: the stage forwards each world frame's header in an empty
//! `TaskFrame` (no robot has a task).
