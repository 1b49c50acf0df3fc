//! Faceflow engine.
