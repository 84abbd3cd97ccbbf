//! Threat field, Eq. 1 (SPEC §2). (Being written.)
