//! Fan-out from the stage thread to the browsers: a bounded queue per client that
//! drops its oldest frame when full, so a slow client only ever loses its own frames.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use crossbeam::channel::{Receiver, Sender, TrySendError, bounded};

/// Frames a client's queue holds; the oldest goes when a new one arrives.
pub const QUEUE_FRAMES: usize = 4;

/// What a stream message carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The field's dimensions (rare; re-sent every few seconds).
    Geometry,
    /// One world frame with tasks, paths and referee state (up to 60 Hz).
    World,
    /// The latency panel (about once a second).
    Stats,
}

/// One encoded message, shared by every client it is queued for.
#[derive(Clone, Debug)]
pub struct Message {
    /// What it is.
    pub kind: Kind,
    /// JSON text.
    pub text: Arc<str>,
}

struct Client {
    id: u64,
    sender: Sender<Message>,
    /// The hub's own end of the client's queue: it takes the oldest frame out when the
    /// queue is full.
    oldest: Receiver<Message>,
}

#[derive(Default)]
struct Inner {
    clients: Vec<Client>,
    next_id: u64,
    geometry: Option<Message>,
    world: Option<Message>,
    stats: Option<Message>,
}

/// The clients and the newest message of each kind.
pub struct Hub {
    inner: Mutex<Inner>,
    clients: AtomicUsize,
    max_clients: usize,
    dropped: AtomicU64,
}

/// A client's end of its queue; dropping it removes the client.
pub struct Subscription {
    /// Messages for this client, oldest first.
    pub receiver: Receiver<Message>,
    id: u64,
    hub: Arc<Hub>,
}

impl Drop for Subscription {
    fn drop(&mut self) {
        let mut inner = self.hub.lock();
        inner.clients.retain(|client| client.id != self.id);
        self.hub
            .clients
            .store(inner.clients.len(), Ordering::Relaxed);
    }
}

impl Hub {
    /// A hub serving at most `max_clients` streams at once.
    pub fn new(max_clients: usize) -> Arc<Self> {
        Arc::new(Self {
            inner: Mutex::new(Inner::default()),
            clients: AtomicUsize::new(0),
            max_clients,
            dropped: AtomicU64::new(0),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panicking writer thread leaves the lists consistent: keep going.
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// True while any stream client is connected: only then is anything encoded.
    pub fn has_clients(&self) -> bool {
        self.clients.load(Ordering::Relaxed) > 0
    }

    /// Stream clients connected now.
    pub fn client_count(&self) -> usize {
        self.clients.load(Ordering::Relaxed)
    }

    /// Frames dropped from full client queues since the start.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// A new client, its queue primed with the newest geometry, stats and world; `None`
    /// when `max_clients` are connected.
    pub fn subscribe(self: &Arc<Self>) -> Option<Subscription> {
        let mut inner = self.lock();
        if inner.clients.len() >= self.max_clients {
            return None;
        }
        let (sender, receiver) = bounded(QUEUE_FRAMES);
        for message in [&inner.geometry, &inner.stats, &inner.world]
            .into_iter()
            .flatten()
        {
            let _ = sender.try_send(message.clone());
        }
        let id = inner.next_id;
        inner.next_id += 1;
        inner.clients.push(Client {
            id,
            sender,
            oldest: receiver.clone(),
        });
        self.clients.store(inner.clients.len(), Ordering::Relaxed);
        Some(Subscription {
            receiver,
            id,
            hub: Arc::clone(self),
        })
    }

    /// Keeps `text` as the newest message of its kind and offers it to every client,
    /// never waiting: a full queue loses its oldest message.
    pub fn publish(&self, kind: Kind, text: String) {
        let message = Message {
            kind,
            text: Arc::from(text),
        };
        let mut inner = self.lock();
        for client in &inner.clients {
            let mut offered = message.clone();
            loop {
                match client.sender.try_send(offered) {
                    Ok(()) => break,
                    Err(TrySendError::Full(back)) => {
                        let _ = client.oldest.try_recv();
                        self.dropped.fetch_add(1, Ordering::Relaxed);
                        offered = back;
                    }
                    Err(TrySendError::Disconnected(_)) => break,
                }
            }
        }
        match kind {
            Kind::Geometry => inner.geometry = Some(message),
            Kind::World => inner.world = Some(message),
            Kind::Stats => inner.stats = Some(message),
        }
    }

    /// The newest message of `kind`.
    pub fn latest(&self, kind: Kind) -> Option<Arc<str>> {
        let inner = self.lock();
        let message = match kind {
            Kind::Geometry => &inner.geometry,
            Kind::World => &inner.world,
            Kind::Stats => &inner.stats,
        };
        message.as_ref().map(|m| Arc::clone(&m.text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_client_that_never_reads_keeps_only_the_newest() {
        let hub = Hub::new(2);
        let slow = hub.subscribe().expect("room");
        for i in 0..1_000 {
            hub.publish(Kind::World, format!("{i}"));
        }
        assert_eq!(slow.receiver.len(), QUEUE_FRAMES);
        let kept: Vec<String> = slow
            .receiver
            .try_iter()
            .map(|m| m.text.to_string())
            .collect();
        assert_eq!(kept, ["996", "997", "998", "999"]);
        assert!(hub.dropped() >= 996);
    }

    #[test]
    fn newcomers_get_the_newest_state_and_the_limit_holds() {
        let hub = Hub::new(2);
        hub.publish(Kind::Geometry, "g".into());
        hub.publish(Kind::World, "w1".into());
        hub.publish(Kind::World, "w2".into());
        let first = hub.subscribe().expect("room");
        let kinds: Vec<(Kind, String)> = first
            .receiver
            .try_iter()
            .map(|m| (m.kind, m.text.to_string()))
            .collect();
        assert_eq!(
            kinds,
            [(Kind::Geometry, "g".into()), (Kind::World, "w2".into())]
        );
        let _second = hub.subscribe().expect("room");
        assert!(hub.subscribe().is_none());
        assert_eq!(hub.client_count(), 2);
        drop(first);
        assert_eq!(hub.client_count(), 1);
        assert!(hub.subscribe().is_some());
    }
}
