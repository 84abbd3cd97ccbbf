//! Seeded random scenarios. (Being written.)
