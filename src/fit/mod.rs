//! Bauer-law fitting (placeholder module being written).
