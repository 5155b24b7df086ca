//! Logger: every topic to an append-only, crash-safe log of framed records, and replay
//! of such logs back into the topics.
//!
//! Not implemented yet: the stage subscribes to every topic and counts what it
//! receives; it writes no file.
