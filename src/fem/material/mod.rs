//! Hyperelastic material models (placeholder: being written).
