//! The log names its topics as the stack does: a record's topic name is the name of the
//! pipeline topic it was taken from (and `logger replay --topics` takes those names).

use logger::TopicId;
use runtime::topics;
use strum::IntoEnumIterator;

#[test]
fn topic_names_are_the_stacks() {
    let pairs = [
        (TopicId::Camera, topics::CAMERA.name),
        (TopicId::Truth, topics::TRUTH.name),
        (TopicId::Geometry, topics::GEOMETRY.name),
        (TopicId::Detections, topics::DETECTIONS.name),
        (TopicId::World, topics::WORLD.name),
        (TopicId::Referee, topics::REFEREE.name),
        (TopicId::Tasks, topics::TASKS.name),
        (TopicId::Commands, topics::COMMANDS.name),
        (TopicId::Radio, topics::RADIO.name),
        (TopicId::Operator, topics::OPERATOR.name),
        (TopicId::Debug, topics::DEBUG.name),
        (TopicId::Stats, topics::STATS.name),
        (TopicId::TeamLink, topics::TEAM_LINK.name),
        (TopicId::Feedback, topics::FEEDBACK.name),
    ];
    assert_eq!(
        pairs.len(),
        TopicId::iter().count() - 1,
        "every topic but events"
    );
    for (id, name) in pairs {
        assert_eq!(id.name(), name);
        assert_eq!(TopicId::from_name(name), Some(id));
    }
}
