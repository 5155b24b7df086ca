//! ssl-proto
