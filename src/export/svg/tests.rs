//! Unit tests of the figures (integration tests: tests/svg_figures.rs).
