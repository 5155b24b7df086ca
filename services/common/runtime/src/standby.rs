//! Warm standbys: a spare stage process that has read its configuration, loaded its
//! tables, created its node and holds its trigger ([`crate::handover`]), then sleeps
//! until the supervisor promotes it. A promotion only opens the other ports, so a stage
//! that dies is replaced within a frame instead of after a whole process start.
//!
//! A standby waits for a signal: [`PROMOTE`] makes it the stage, SIGTERM or SIGINT ends
//! it without it ever having opened a port. The three are blocked from before `exec`
//! (the supervisor blocks them in the child, and the mask survives `exec`), so none is
//! lost or fatal while the standby is still loading: a promotion sent early takes
//! effect as soon as the loading is done.

use anyhow::{Context as _, Result};
use nix::sys::signal::{SigSet, Signal};

/// The signal that promotes a standby.
pub const PROMOTE: Signal = Signal::SIGUSR1;

/// What a standby was told.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Become the stage: open the ports and run.
    Promote,
    /// Exit without running.
    Stop,
}

/// The signals a standby waits for: [`PROMOTE`], SIGTERM and SIGINT.
pub fn standby_signals() -> SigSet {
    let mut set = SigSet::empty();
    for signal in [PROMOTE, Signal::SIGTERM, Signal::SIGINT] {
        set.add(signal);
    }
    set
}

/// Blocks the standby's signals in the calling thread (async-signal-safe: the
/// supervisor calls it between `fork` and `exec`).
pub fn block_standby_signals() -> std::io::Result<()> {
    standby_signals()
        .thread_block()
        .map_err(std::io::Error::from)
}

/// Sleeps until the supervisor's order arrives. After a promotion SIGTERM and SIGINT
/// are delivered as usual again (the stage loop handles them); [`PROMOTE`] stays
/// blocked, so a second promotion is a no-op rather than the signal's default exit.
pub fn wait_for_order() -> Result<Order> {
    let signals = standby_signals();
    // Blocked already when the supervisor started this process; block again for a
    // standby started by hand.
    signals
        .thread_block()
        .context("blocking the standby's signals")?;
    let signal = signals
        .wait()
        .context("waiting for the supervisor's order")?;
    let mut stop = SigSet::empty();
    stop.add(Signal::SIGTERM);
    stop.add(Signal::SIGINT);
    stop.thread_unblock()
        .context("unblocking SIGTERM and SIGINT")?;
    Ok(if signal == PROMOTE {
        Order::Promote
    } else {
        Order::Stop
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_promotion_sent_while_loading_is_kept_until_the_wait() {
        // Like a supervisor's child: the signals are blocked before the order is sent,
        // and the order is sent before the wait begins.
        let waiter = std::thread::spawn(|| {
            block_standby_signals().expect("block");
            nix::sys::pthread::pthread_kill(nix::sys::pthread::pthread_self(), PROMOTE)
                .expect("send to self");
            wait_for_order().expect("order")
        });
        assert_eq!(waiter.join().expect("thread"), Order::Promote);
    }

    #[test]
    fn sigterm_to_a_standby_is_an_order_to_stop() {
        let waiter = std::thread::spawn(|| {
            block_standby_signals().expect("block");
            nix::sys::pthread::pthread_kill(nix::sys::pthread::pthread_self(), Signal::SIGTERM)
                .expect("send to self");
            wait_for_order().expect("order")
        });
        assert_eq!(waiter.join().expect("thread"), Order::Stop);
    }
}
