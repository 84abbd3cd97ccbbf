//! Resource–target assignment, Eq. 3–4 (SPEC §4). (Being written.)
