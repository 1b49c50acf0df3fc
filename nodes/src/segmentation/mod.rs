//! Segmentation (placeholder).
