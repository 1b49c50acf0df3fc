//! Declarations of the histogram and segmentation nodes' parameters.

use serde::{Deserialize, Serialize};

use super::classify::{SegmentationParams, TrainingBox};
use super::histogram::HistogramParams;
use super::tissue_table::{TissueTable, DEFAULT_TISSUE_TABLE_RON};
use crate::decl::{Declared, Field};

impl Declared for HistogramParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::int("bins", 2, 100_000, "", "number of bins"),
            Field::floats("range_hu", 2, -1e5, 1e5, "HU", "histogram range [lo, hi]"),
            Field::float("smoothing_sigma_bins", 0.0, 100.0, "bins", "Gaussian smoothing before peak search"),
            Field::float("min_prominence_ratio", 1.0, 1e6, "", "peak / separating valley ratio for a peak to count"),
        ]
    }
}

/// The segmentation node's parameters: the tissue table, training regions and where class
/// boundaries go (the rest of [`SegmentationParams`] keeps its defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentParams {
    /// Tissues with labels, centroids and materials. Default: Table 5.5
    /// ([`DEFAULT_TISSUE_TABLE_RON`]).
    pub tissues: TissueTable,
    /// Training boxes. Default none.
    pub training_boxes: Vec<TrainingBox>,
    /// Class boundaries at the histogram minima between centroids instead of midway. Default false.
    pub thresholds_at_histogram_minima: bool,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            tissues: ron::from_str(DEFAULT_TISSUE_TABLE_RON).expect("the default tissue table parses"),
            training_boxes: vec![],
            thresholds_at_histogram_minima: false,
        }
    }
}

impl Declared for SegmentParams {
    fn fields() -> Vec<Field> {
        vec![
            Field::record::<TissueTable>(
                "tissues",
                "TissueTable",
                "tissue table (Table 5.5 by default); usually include(\"tissues.ron\")",
            ),
            Field::record::<Vec<TrainingBox>>(
                "training_boxes",
                "[TrainingBox]",
                "training regions: [(tissue: \"fat\", min: (..), max: (..), in_mm: true)]",
            ),
            Field::bool("thresholds_at_histogram_minima", "put class boundaries at histogram minima instead of midway"),
        ]
    }
}

impl SegmentParams {
    /// The parameters of [`segment`](super::segment) these give.
    pub fn segmentation(&self) -> SegmentationParams {
        SegmentationParams {
            training_boxes: self.training_boxes.clone(),
            thresholds_at_histogram_minima: self.thresholds_at_histogram_minima,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_tissue_table_is_table_5_5() {
        let d = SegmentParams::default();
        assert_eq!(d.tissues, TissueTable::from_ron_str(DEFAULT_TISSUE_TABLE_RON).unwrap());
        assert_eq!(d.segmentation(), SegmentationParams::default());
        let canon = crate::decl::canon_record::<TissueTable>(DEFAULT_TISSUE_TABLE_RON).unwrap();
        assert_eq!(crate::decl::defaults::<SegmentParams>()["tissues"], canon);
    }
}
