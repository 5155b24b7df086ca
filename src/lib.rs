//! End-to-end tests and benchmarks of the SSL stack live in `tests/` and `benches/`.
