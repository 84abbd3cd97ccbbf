//! Trajectory generation, Eq. 5–9 (SPEC §5). (Being written.)
