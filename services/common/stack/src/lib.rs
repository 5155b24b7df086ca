//! What every process of the stack shares that is not IPC: the match configuration and
//! the [`StageConfig`] each stage library implements for its own section, the one
//! clock of the pipeline, the latency histograms a stage records, and the accounting
//! that merges them into per-stage and end-to-end figures, and where the stack's files
//! live.
//!
//! Nothing here touches shared memory, so the stage libraries, the viewer's latency
//! panel and the supervisor's report use it without linking iceoryx2; `runtime` adds
//! the ports, topics and the stage loop on top.

pub mod accounting;
pub mod clock;
pub mod config;
pub mod paths;
pub mod stats;

pub use config::{MatchConfig, StageConfig};
