//! End-to-end tests, benchmarks and the bare-spine relay of the SSL stack live in `tests/`, `benches/` and `src/bin/`.
