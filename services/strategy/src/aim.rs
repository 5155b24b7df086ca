//! AimToGoal (paper section 6, Algorithm 1): the open angle intervals of the opponent's
//! goal as seen from the ball, and the centre of the widest.
//!
//! The goal's angle range φ runs from the ball to the two posts. Every robot not behind
//! the ball's x blocks the interval between its two tangent lines from the ball (its
//! `blockedStart` and `blockedEnd`); the interval ends inside φ are swept in angle order
//! together with φ's own ends (with their types swapped), and every range from a
//! `blockedEnd` to a `blockedStart` is open. The widest open range is the aim; with none
//! open, a post chosen at random.

use nalgebra::Point2;
use rand::RngExt;

/// Where to shoot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    /// The point on the goal line to shoot at.
    pub target: Point2<f64>,
    /// Direction from the ball, rad.
    pub angle: f64,
    /// Width of the open interval aimed through, rad (0 when the goal is covered).
    pub open_rad: f64,
    /// False when no interval is open and a post was chosen.
    pub open: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// A blocked interval ends here (open space may start).
    BlockedEnd,
    /// A blocked interval starts here.
    BlockedStart,
}

/// AimToGoal from `ball` at the goal between `posts` (the goal line is at the posts'
/// x, which must be ahead of the ball in +x), with round `obstacles` of `radius` (a
/// robot's hull plus the ball's radius). `inset` moves the posts inward so a shot at
/// the edge still goes in. `pick_post` chooses a post when nothing is open.
pub fn aim_to_goal(
    ball: Point2<f64>,
    posts: [Point2<f64>; 2],
    obstacles: impl IntoIterator<Item = Point2<f64>>,
    radius: f64,
    inset: f64,
    pick_post: &mut impl rand::Rng,
) -> Aim {
    let (low_post, high_post) = if posts[0].y <= posts[1].y {
        (posts[0], posts[1])
    } else {
        (posts[1], posts[0])
    };
    let low = Point2::new(low_post.x, low_post.y + inset);
    let high = Point2::new(high_post.x, high_post.y - inset);
    let angle_to = |p: Point2<f64>| (p.y - ball.y).atan2(p.x - ball.x);
    // φ: the goal's range as seen from the ball (lower post first: smaller angle when
    // the goal is ahead in +x).
    let (phi_start, phi_end) = (angle_to(low), angle_to(high));
    let goal_line_x = low.x;
    let point_at = |angle: f64| {
        let dx = goal_line_x - ball.x;
        Point2::new(goal_line_x, ball.y + angle.tan() * dx)
    };
    if !(phi_start.is_finite() && phi_end.is_finite()) || phi_end <= phi_start {
        let target = Point2::new(goal_line_x, (low.y + high.y) / 2.0);
        return Aim {
            target,
            angle: angle_to(target),
            open_rad: 0.0,
            open: false,
        };
    }
    let mut events: Vec<(f64, Kind)> = Vec::new();
    // φ's ends with their types swapped: the range opens at its start, closes at its end.
    events.push((phi_start, Kind::BlockedEnd));
    events.push((phi_end, Kind::BlockedStart));
    let mut depth_at_start = 0i32;
    for obstacle in obstacles {
        if obstacle.x < ball.x || !(obstacle.x.is_finite() && obstacle.y.is_finite()) {
            continue;
        }
        let to = obstacle - ball;
        let distance = to.norm();
        let centre = to.y.atan2(to.x);
        let half = if distance <= radius {
            std::f64::consts::FRAC_PI_2
        } else {
            (radius / distance).asin()
        };
        let (start, end) = (centre - half, centre + half);
        if end <= phi_start || start >= phi_end {
            continue;
        }
        if start <= phi_start {
            depth_at_start += 1;
        } else {
            events.push((start, Kind::BlockedStart));
        }
        if end < phi_end {
            events.push((end, Kind::BlockedEnd));
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    // Sweep: the depth counts the blocked intervals covering the current angle; φ's
    // start counts as an end and its end as a start, so the range outside φ is blocked.
    let mut depth = 1 + depth_at_start;
    let mut open_since: Option<f64> = None;
    let mut best: Option<(f64, f64)> = None;
    for (angle, kind) in events {
        match kind {
            Kind::BlockedEnd => {
                depth -= 1;
                if depth == 0 {
                    open_since = Some(angle);
                }
            }
            Kind::BlockedStart => {
                if depth == 0
                    && let Some(since) = open_since.take()
                {
                    let width = angle - since;
                    if best.is_none_or(|(w, _)| width > w) {
                        best = Some((width, (since + angle) / 2.0));
                    }
                }
                depth += 1;
            }
        }
    }
    match best {
        Some((width, angle)) if width > 0.0 => Aim {
            target: point_at(angle),
            angle,
            open_rad: width,
            open: true,
        },
        _ => {
            let target = if pick_post.random_bool(0.5) {
                low
            } else {
                high
            };
            Aim {
                target,
                angle: angle_to(target),
                open_rad: 0.0,
                open: false,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    const POSTS: [Point2<f64>; 2] = [Point2::new(4.5, -0.5), Point2::new(4.5, 0.5)];

    fn aim(ball: Point2<f64>, obstacles: &[Point2<f64>]) -> Aim {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        aim_to_goal(ball, POSTS, obstacles.iter().copied(), 0.11, 0.0, &mut rng)
    }

    #[test]
    fn an_empty_goal_is_aimed_at_its_centre() {
        let a = aim(Point2::new(2.0, 0.0), &[]);
        assert!(a.open && a.target.y.abs() < 1e-9, "{a:?}");
        let full = 2.0 * (0.5f64 / 2.5).atan();
        assert!((a.open_rad - full).abs() < 1e-9);
    }

    #[test]
    fn robots_behind_the_ball_do_not_block() {
        let a = aim(Point2::new(2.0, 0.0), &[Point2::new(1.5, 0.0)]);
        assert!((a.target.y).abs() < 1e-9, "{a:?}");
    }
}
