//! Handing a stage's trigger over from a process that died to its successor, without
//! losing the frame in flight.
//!
//! A stage declares its trigger and the topic it answers on ([`crate::Stage::hold_trigger`]);
//! every process of it, a waiting standby too, then subscribes to the trigger and
//! listens on it from its load step on. The frame its predecessor was handling when it
//! died, and any that arrives while the successor opens its other ports, is queued
//! for the successor instead of being published to nobody; without it, a promoted stage
//! waited for the next frame, most of a frame period. The process also watches its own
//! output topic, so at the take-over it knows the last frame its predecessor published
//! and skips the queued frames that were handled already: downstream gets each frame
//! once. (The cameras of one tick share its camera frame id, so with two cameras the
//! second camera's frame of the tick the predecessor had begun is skipped too.)

use std::any::Any;
use std::collections::HashMap;

use anyhow::Result;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use ipc_types::Frame;

use crate::ports::Input;
use crate::topics::Topic;

/// The triggers a process holds and the outputs it watches, until it takes over.
#[derive(Default)]
pub(crate) struct Handover {
    triggers: HashMap<&'static str, Held>,
    outputs: Vec<Box<dyn Watched>>,
}

/// A trigger held: its input and its listener, until the stage's open step takes them.
struct Held {
    input: Option<Box<dyn HeldInput>>,
    listener: Option<Listener<ipc::Service>>,
}

impl Handover {
    /// Holds a trigger's input and listener, and watches the stage's output through
    /// `watcher` (a subscriber like any reader's: it keeps the newest few frames, one
    /// of which may derive from no camera frame).
    pub(crate) fn hold<I: Frame, O: Frame>(
        &mut self,
        (input, listener): (Input<I>, Listener<ipc::Service>),
        watcher: Input<O>,
    ) {
        self.outputs.push(Box::new(watcher));
        self.triggers.insert(
            input.topic(),
            Held {
                input: Some(Box::new(input)),
                listener: Some(listener),
            },
        );
    }

    /// Takes over from the predecessor, which is gone by now: every held trigger skips
    /// the queued frames of camera frames up to the last one the predecessor published
    /// on a watched output. The watchers close.
    pub(crate) fn take_over(&mut self) -> Result<()> {
        let mut handled = None;
        for output in &mut self.outputs {
            handled = handled.max(output.last_camera_frame()?);
        }
        self.outputs.clear();
        for held in self.triggers.values_mut() {
            if let Some(input) = &mut held.input {
                input.skip_handled_through(handled);
            }
        }
        Ok(())
    }

    /// The held input of `topic`, if it is held.
    pub(crate) fn input<T: Frame>(&mut self, topic: &Topic<T>) -> Option<Input<T>> {
        let input = self.triggers.get_mut(topic.name)?.input.take()?;
        input
            .into_any()
            .downcast::<Input<T>>()
            .ok()
            .map(|input| *input)
    }

    /// The held listener of `topic`, if it is held.
    pub(crate) fn listener<T: Frame>(
        &mut self,
        topic: &Topic<T>,
    ) -> Option<Listener<ipc::Service>> {
        self.triggers.get_mut(topic.name)?.listener.take()
    }
}

/// A held input, whatever its frame type.
trait HeldInput {
    fn skip_handled_through(&mut self, camera_frame_id: Option<u64>);
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<T: Frame> HeldInput for Input<T> {
    fn skip_handled_through(&mut self, camera_frame_id: Option<u64>) {
        Input::skip_handled_through(self, camera_frame_id);
    }

    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// A watched output, whatever its frame type.
trait Watched {
    /// The newest camera frame id among the frames queued, of those that derive from
    /// a camera frame.
    fn last_camera_frame(&mut self) -> Result<Option<u64>>;
}

impl<T: Frame> Watched for Input<T> {
    fn last_camera_frame(&mut self) -> Result<Option<u64>> {
        let mut newest = None;
        self.drain(|frame| {
            let header = frame.header();
            if header.capture_time_ns != 0 {
                newest = newest.max(Some(header.camera_frame_id));
            }
        })?;
        Ok(newest)
    }
}

#[cfg(test)]
mod tests {
    use iceoryx2::prelude::*;
    use ipc_types::{DetectionFrame, FrameHeader, StageId, TaskFrame, WorldFrame};

    use crate::ipc::Prefix;
    use crate::stage::{Context, Stage, StageArgs};
    use crate::{Input, Output, topics};

    /// Removes the stack's files however the test ends.
    struct Cleanup(Prefix);

    impl Drop for Cleanup {
        fn drop(&mut self) {
            let _ = self.0.remove_leftovers();
        }
    }

    fn from_camera(camera_frame_id: u64) -> FrameHeader {
        FrameHeader {
            camera_frame_id,
            capture_time_ns: 1_000 + camera_frame_id,
            ..FrameHeader::default()
        }
    }

    /// A strategy's scene: the stage, the tracker's output, and the ports of the
    /// upstream and the dead predecessor, which stay while the scene does.
    struct Scene {
        stage: Stage,
        world: Output<WorldFrame>,
        _left: (Node<ipc::Service>, Output<TaskFrame>, Node<ipc::Service>),
        _cleanup: Cleanup,
    }

    /// A stack of its own with a strategy stage holding the world, an upstream tracker
    /// and the strategy's predecessor, which published tasks for camera frames up to
    /// `answered` of the worlds `1..=sent`.
    fn strategy_after(name: &str, sent: u64, answered: u64) -> Scene {
        let prefix = Prefix::new(&format!("{name}-{}", std::process::id())).expect("prefix");
        let cleanup = Cleanup(prefix.clone());
        let tracker = prefix.node("tracker").expect("node");
        let mut world = Output::open(&tracker, &topics::WORLD).expect("world");
        let stage = Stage::new(StageId::Strategy, &StageArgs::with_prefix(&prefix)).expect("stage");
        stage
            .hold_trigger(&topics::WORLD, &topics::TASKS)
            .expect("hold");
        let predecessor = prefix.node("predecessor").expect("node");
        let mut tasks: Output<TaskFrame> =
            Output::open(&predecessor, &topics::TASKS).expect("tasks");
        for id in 1..=sent {
            world.send(from_camera(id), |_| {}).expect("world");
            if id <= answered {
                tasks.send(from_camera(id), |_| {}).expect("tasks");
            }
        }
        // Frames of no camera frame (a radio's stops, a geometry) say nothing of what
        // was handled.
        tasks.send(FrameHeader::default(), |_| {}).expect("tasks");
        // The predecessor's ports stay as a killed process leaves them until its
        // resources are removed, which waits for the take-over.
        Scene {
            stage,
            world,
            _left: (tracker, tasks, predecessor),
            _cleanup: cleanup,
        }
    }

    /// The world frames the stage's trigger hands it: at the take-over, then after
    /// `then` more are sent.
    fn taken(scene: &mut Scene, then: &[u64]) -> Vec<Option<u64>> {
        let Scene { stage, world, .. } = scene;
        stage.take_over().expect("take over");
        let mut input = stage.subscribe(&topics::WORLD).expect("held input");
        let mut ctx = Context::new(16_666_667);
        let mut take = |input: &mut Input<WorldFrame>| {
            input
                .take(&mut ctx)
                .expect("take")
                .map(|world| world.header.camera_frame_id)
        };
        let mut taken = vec![take(&mut input)];
        for &id in then {
            world.send(from_camera(id), |_| {}).expect("world");
            taken.push(take(&mut input));
        }
        taken
    }

    #[test]
    fn the_frame_a_dead_stage_was_handling_goes_to_its_successor() {
        let mut scene = strategy_after("ho-fly", 2, 1);
        assert_eq!(taken(&mut scene, &[3]), [Some(2), Some(3)]);
    }

    #[test]
    fn a_frame_the_dead_stage_answered_is_not_handled_again() {
        let mut scene = strategy_after("ho-ans", 2, 2);
        // Only the frames queued at the take-over are checked: a camera frame id that
        // starts again (a simulator started anew) is handled.
        assert_eq!(taken(&mut scene, &[3, 1]), [None, Some(3), Some(1)]);
    }

    #[test]
    fn every_frame_a_dead_stage_left_unanswered_goes_to_its_successor() {
        let prefix = Prefix::new(&format!("ho-each-{}", std::process::id())).expect("prefix");
        let _cleanup = Cleanup(prefix.clone());
        let vision = prefix.node("vision").expect("node");
        let mut detections: Output<DetectionFrame> =
            Output::open(&vision, &topics::DETECTIONS).expect("detections");
        let mut stage =
            Stage::new(StageId::Tracker, &StageArgs::with_prefix(&prefix)).expect("stage");
        stage
            .hold_trigger(&topics::DETECTIONS, &topics::WORLD)
            .expect("hold");
        let predecessor = prefix.node("predecessor").expect("node");
        let mut world: Output<WorldFrame> =
            Output::open(&predecessor, &topics::WORLD).expect("world");
        detections.send(from_camera(7), |_| {}).expect("detections");
        world.send(from_camera(7), |_| {}).expect("world");
        detections.send(from_camera(8), |_| {}).expect("detections");
        let _dead_but_not_removed = (world, predecessor);
        stage.take_over().expect("take over");
        let mut input = stage.subscribe(&topics::DETECTIONS).expect("held input");
        let mut ctx = Context::new(16_666_667);
        let mut handed = Vec::new();
        input
            .take_each(&mut ctx, |_, frame| {
                handed.push(frame.header.camera_frame_id);
                Ok(())
            })
            .expect("take each");
        assert_eq!(handed, [8]);
    }
}
