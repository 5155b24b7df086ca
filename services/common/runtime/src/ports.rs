//! Typed ends of a topic: [`Input`] takes the newest frame, [`Output`] fills a frame in
//! place in shared memory, stamps its header and wakes the subscribers; and the
//! [`Services`] a process opened, which ports are created from.

use std::any::Any;
use std::cell::RefCell;
use std::collections::HashMap;
use std::collections::hash_map::Entry;

use anyhow::{Result, anyhow};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use ipc_types::{Frame, FrameHeader};

use crate::ipc::{retry_after_removing_dead_nodes, service_name};
use crate::stage::Context;
use crate::topics::Topic;
use stack::clock::monotonic_ns;

/// The receiving end of a topic.
pub struct Input<T: Frame> {
    topic: &'static str,
    subscriber: Subscriber<ipc::Service, T, ()>,
    newest: Option<Sample<ipc::Service, T, ()>>,
    sequences: SequenceGaps,
    /// Frames of camera frames up to this one were handled by the stage's previous
    /// process: skipped among those queued when it took over ([`crate::handover`]).
    handled_through: Option<u64>,
}

impl<T: Frame> Input<T> {
    /// Subscribes to `topic` through `node`.
    pub fn open(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self> {
        Self::subscribe(node, &pubsub_service(node, topic)?, topic, false)
    }

    /// Subscribes to `topic` through `node` with the logger's catch-up buffer
    /// ([`Topic::catch_up`]): for a reader outside any stage that needs every frame and
    /// drains them only now and then (the supervisor's radio frames).
    pub fn open_catching_up(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self> {
        Self::subscribe(node, &pubsub_service(node, topic)?, topic, true)
    }

    /// Subscribes to `topic` of `service`, asking for its logger catch-up
    /// ([`Topic::catch_up`]) rather than its history when `catching_up`: a restarted
    /// logger gets the frames it missed.
    pub(crate) fn subscribe(
        node: &Node<ipc::Service>,
        service: &PubSubService<T>,
        topic: &Topic<T>,
        catching_up: bool,
    ) -> Result<Self> {
        let (buffer, history) = if catching_up {
            (topic.max_buffer(), topic.kept())
        } else {
            (topic.buffer.max(topic.history), topic.history)
        };
        let subscriber = retry_after_removing_dead_nodes(node, || {
            service
                .subscriber_builder()
                .buffer_size(buffer)
                .history_request(history)
                .create()
        })
        .map_err(|e| anyhow!("subscribing to {}: {e:?}", topic.name))?;
        Ok(Self {
            topic: topic.name,
            subscriber,
            newest: None,
            sequences: SequenceGaps::default(),
            handled_through: None,
        })
    }

    /// The topic's name.
    pub(crate) fn topic(&self) -> &'static str {
        self.topic
    }

    /// Skips, among the frames queued now, those of camera frames up to
    /// `camera_frame_id`: the stage's previous process handled them.
    pub(crate) fn skip_handled_through(&mut self, camera_frame_id: Option<u64>) {
        self.handled_through = camera_frame_id;
    }

    /// Takes the newest frame that arrived since the last call, for a trigger topic.
    ///
    /// Older queued frames are dropped, and every frame of the publisher this stage
    /// never handled (dropped here or overwritten in a full buffer) is counted as
    /// skipped. The frame becomes the context's current frame: outputs published while
    /// handling it carry its camera frame id and capture time, and the runtime records
    /// its age and processing time.
    pub fn take(&mut self, ctx: &mut Context) -> Result<Option<&T>> {
        if !self.receive_newest()? {
            return Ok(None);
        }
        // Only the frames queued at the take-over can have been handled before.
        let handled_through = self.handled_through.take();
        if self
            .newest
            .take_if(|sample| handled_before(handled_through, sample.payload().header()))
            .is_some()
        {
            return Ok(None);
        }
        let Some(sample) = &self.newest else {
            return Ok(None);
        };
        let header = *sample.payload().header();
        ctx.count_skipped(self.sequences.gap(sample.origin(), header.sequence));
        ctx.begin(&header);
        Ok(Some(sample.payload()))
    }

    /// Hands every frame that arrived since the last call to `each`, oldest first, each
    /// as the context's current frame (so `each` may publish what derives from it): for
    /// stages that need every frame (the logger, a tracker fed by several cameras).
    pub fn take_each(
        &mut self,
        ctx: &mut Context,
        mut each: impl FnMut(&mut Context, &T) -> Result<()>,
    ) -> Result<usize> {
        self.newest = None;
        let mut failed = None;
        let handled_through = self.handled_through.take();
        let count = self.drain_samples(|sample, sequences| {
            let header = *sample.payload().header();
            if handled_before(handled_through, &header) {
                return;
            }
            ctx.count_skipped(sequences.gap(sample.origin(), header.sequence));
            ctx.begin(&header);
            if let Err(error) = each(ctx, sample.payload()) {
                failed.get_or_insert(error);
            }
        })?;
        failed.map_or(Ok(count), Err)
    }

    /// Hands every frame that arrived since the last call to `each`, oldest first,
    /// outside any stage (the supervisor's stats).
    pub fn drain(&mut self, mut each: impl FnMut(&T)) -> Result<usize> {
        self.newest = None;
        self.drain_samples(|sample, _| each(sample.payload()))
    }

    fn drain_samples(
        &mut self,
        mut each: impl FnMut(&Sample<ipc::Service, T, ()>, &mut SequenceGaps),
    ) -> Result<usize> {
        let mut count = 0;
        while let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|e| anyhow!("receiving from {}: {e:?}", self.topic))?
        {
            each(&sample, &mut self.sequences);
            count += 1;
        }
        Ok(count)
    }

    /// The newest frame received so far, for a side input: the value stays until a
    /// newer one arrives.
    pub fn latest(&mut self) -> Result<Option<&T>> {
        self.receive_newest()?;
        Ok(self.newest.as_ref().map(|sample| sample.payload()))
    }

    /// Receives everything queued and keeps only the newest; true if anything arrived.
    /// Holds at most one sample at a time, so a topic with one borrowed sample a
    /// subscriber (the camera) suffices.
    fn receive_newest(&mut self) -> Result<bool> {
        let topic = self.topic;
        let failed = |e: &dyn std::fmt::Debug| anyhow!("receiving from {topic}: {e:?}");
        let pending = |subscriber: &Subscriber<ipc::Service, T, ()>| {
            subscriber.has_samples().map_err(|e| failed(&e))
        };
        if !pending(&self.subscriber)? {
            return Ok(false);
        }
        self.newest = None;
        while let Some(sample) = self.subscriber.receive().map_err(|e| failed(&e))? {
            if !pending(&self.subscriber)? {
                self.newest = Some(sample);
                break;
            }
        }
        Ok(self.newest.is_some())
    }
}

/// Whether `header`'s frame derives from a camera frame up to `handled_through`, which
/// the stage's previous process handled.
fn handled_before(handled_through: Option<u64>, header: &FrameHeader) -> bool {
    handled_through
        .is_some_and(|through| header.capture_time_ns != 0 && header.camera_frame_id <= through)
}

/// Finds the frames a subscriber never saw from the gaps in each publisher's sequence
/// numbers. A publisher that restarts gets a new id, so its new count starts fresh.
#[derive(Default)]
struct SequenceGaps {
    last: HashMap<UniquePublisherId, u64>,
}

impl SequenceGaps {
    /// Publishers remembered at most; restarts would otherwise grow the map forever.
    const REMEMBERED: usize = 64;

    /// Frames of `publisher` missed before the one numbered `sequence`.
    fn gap(&mut self, publisher: UniquePublisherId, sequence: u64) -> u64 {
        if self.last.len() >= Self::REMEMBERED && !self.last.contains_key(&publisher) {
            self.last.clear();
        }
        match self.last.insert(publisher, sequence) {
            Some(last) if sequence > last => sequence - last - 1,
            _ => 0,
        }
    }
}

/// The sending end of a topic.
pub struct Output<T: Frame> {
    topic: &'static str,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    sequence: u64,
}

impl<T: Frame> Output<T> {
    /// Opens `topic` for publishing through `node`.
    pub fn open(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self> {
        Self::create(
            node,
            &pubsub_service(node, topic)?,
            &event_service(node, topic)?,
            topic,
        )
    }

    /// Publishes to `topic` of `service`, waking the listeners of `events`.
    pub(crate) fn create(
        node: &Node<ipc::Service>,
        service: &PubSubService<T>,
        events: &EventService,
        topic: &Topic<T>,
    ) -> Result<Self> {
        let publisher = retry_after_removing_dead_nodes(node, || {
            service.publisher_builder().max_loaned_samples(1).create()
        })
        .map_err(|e| anyhow!("publishing to {}: {e:?}", topic.name))?;
        let notifier = retry_after_removing_dead_nodes(node, || events.notifier_builder().create())
            .map_err(|e| anyhow!("notifying on {}: {e:?}", topic.name))?;
        Ok(Self {
            topic: topic.name,
            publisher,
            notifier,
            sequence: 0,
        })
    }

    /// Publishes a frame derived from the context's current frame.
    ///
    /// The frame is loaned in shared memory, [cleared](Frame::clear), filled by `fill`
    /// in place (never built on the stack), stamped with the header and sent; then the
    /// subscribers are woken.
    pub fn publish(&mut self, ctx: &mut Context, fill: impl FnOnce(&mut T)) -> Result<()> {
        self.send(ctx.source(), fill)?;
        ctx.mark_published();
        Ok(())
    }

    /// Publishes a frame with `source`'s camera frame id and capture time, outside any
    /// stage context (the stats heartbeat, tools, tests).
    pub fn send(&mut self, source: FrameHeader, fill: impl FnOnce(&mut T)) -> Result<()> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| anyhow!("loaning a {} frame: {e:?}", self.topic))?;
        // SAFETY: the payload lies in a shared-memory segment that the kernel zero-filled
        // when iceoryx2 created it and that only earlier frames of this topic wrote since,
        // so every byte is initialised; `T: Pod`, so any bytes are a valid `T`.
        let mut sample = unsafe { sample.assume_init() };
        let frame = sample.payload_mut();
        frame.clear();
        fill(frame);
        *frame.header_mut() = FrameHeader {
            sequence: self.sequence,
            publish_time_ns: monotonic_ns(),
            ..source
        };
        sample
            .send()
            .map_err(|e| anyhow!("sending a {} frame: {e:?}", self.topic))?;
        self.sequence += 1;
        self.notifier
            .notify()
            .map_err(|e| anyhow!("waking subscribers of {}: {e:?}", self.topic))?;
        Ok(())
    }
}

impl<T: Frame> Output<T> {
    /// Connects subscribers that arrived since the last send and hands them the topic's
    /// history. Sending does this too; a publisher that sends rarely (the geometry)
    /// calls this regularly so that a restarted stage gets the history at once.
    pub fn update_connections(&self) -> Result<()> {
        use iceoryx2::port::update_connections::UpdateConnections;
        self.publisher
            .update_connections()
            .map_err(|e| anyhow!("connecting subscribers of {}: {e:?}", self.topic))
    }
}

/// The event listener that wakes a process when `topic` has a new frame.
pub fn open_listener<T: Frame>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<Listener<ipc::Service>> {
    listener(node, &event_service(node, topic)?, topic)
}

/// A listener on `events`, the event service of `topic`.
pub(crate) fn listener<T: Frame>(
    node: &Node<ipc::Service>,
    events: &EventService,
    topic: &Topic<T>,
) -> Result<Listener<ipc::Service>> {
    retry_after_removing_dead_nodes(node, || events.listener_builder().create())
        .map_err(|e| anyhow!("listening on {}: {e:?}", topic.name))
}

/// A topic's publish-subscribe service.
pub(crate) type PubSubService<T> = publish_subscribe::PortFactory<ipc::Service, T, ()>;

/// A topic's event service.
pub(crate) type EventService = event::PortFactory<ipc::Service>;

/// The services a process opened, by topic name, opened on first use. A standby opens
/// all of them while it loads ([`crate::topics::each`]), so that its promotion only
/// creates ports: opening a service costs about as much again as the port.
#[derive(Default)]
pub(crate) struct Services {
    pubsub: RefCell<HashMap<&'static str, Box<dyn Any>>>,
    events: RefCell<HashMap<&'static str, EventService>>,
}

impl Services {
    /// Calls `use_service` with the publish-subscribe service of `topic`.
    pub(crate) fn pubsub<T: Frame, R>(
        &self,
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
        use_service: impl FnOnce(&PubSubService<T>) -> Result<R>,
    ) -> Result<R> {
        let mut opened = self.pubsub.borrow_mut();
        let service = match opened.entry(topic.name) {
            Entry::Occupied(entry) => entry.into_mut(),
            Entry::Vacant(entry) => entry.insert(Box::new(pubsub_service(node, topic)?)),
        };
        let service = service
            .downcast_ref::<PubSubService<T>>()
            .ok_or_else(|| anyhow!("topic {} was opened with another frame type", topic.name))?;
        use_service(service)
    }

    /// Calls `use_service` with the event service of `topic`.
    pub(crate) fn events<T: Frame, R>(
        &self,
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
        use_service: impl FnOnce(&EventService) -> Result<R>,
    ) -> Result<R> {
        let mut opened = self.events.borrow_mut();
        let service = match opened.entry(topic.name) {
            Entry::Occupied(entry) => entry.into_mut(),
            Entry::Vacant(entry) => entry.insert(event_service(node, topic)?),
        };
        use_service(service)
    }

    /// Opens both services of `topic`, if not open yet.
    pub(crate) fn open<T: Frame>(&self, node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<()> {
        self.pubsub(node, topic, |_| Ok(()))?;
        self.events(node, topic, |_| Ok(()))
    }
}

/// Processes that may have a service open at once: every stage and its standby (which
/// opens every topic), the supervisor, and tools, tests and viewers beside them.
const MAX_NODES: usize = 48;

fn pubsub_service<T: Frame>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<PubSubService<T>> {
    node.service_builder(&service_name(topic.name)?)
        .publish_subscribe::<T>()
        .history_size(topic.kept())
        .subscriber_max_buffer_size(topic.max_buffer())
        .subscriber_max_borrowed_samples(topic.borrowed)
        .max_subscribers(topic.max_subscribers)
        .max_publishers(topic.max_publishers)
        .max_nodes(MAX_NODES)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| anyhow!("opening topic {}: {e:?}", topic.name))
}

fn event_service<T: Frame>(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<EventService> {
    node.service_builder(&service_name(topic.name)?)
        .event()
        .max_notifiers(topic.max_publishers)
        .max_nodes(MAX_NODES)
        .max_listeners(topic.max_subscribers)
        .open_or_create()
        .map_err(|e| anyhow!("opening events of {}: {e:?}", topic.name))
}
