//! Which function computes each declared kind: the one table that ties `kinds/*.ron` to code.

use super::{
    bivariate, bivariate_expressions, evaluation, expressions, fem, imaging, landmarks, mesh, model_mesh, plan_basis,
    registration, render, scan_model, surgery, util, Catalog,
};

/// Binds every shipped kind to its function; `Catalog::bind` takes the rest from the declaration.
pub(super) fn bind_all(c: &mut Catalog) {
    c.bind("SpringStiffness", bivariate::run_stiffness);
    c.bind("SpringMesh", bivariate::run_springs);
    c.bind("SolveBivariate", bivariate::run_solve);
    c.bind("CompareFields", bivariate::run_compare);
    c.bind("BivariateActionUnitBasis", bivariate_expressions::run_basis);
    c.bind("ErrorVolume", evaluation::run_volume);
    c.bind("ClinicalRatios", evaluation::run_clinical);
    c.bind("ErrorMap", evaluation::run_map);
    c.bind("ProfileLines", evaluation::run_profile);
    c.bind("MeshToHeightField", evaluation::run_scan_convert);
    c.bind("Muscles", expressions::run_muscles);
    c.bind("ActionUnitBasis", expressions::run_basis);
    c.bind("Superpose", expressions::run_superpose);
    c.bind("ExpressionGrid", expressions::run_grid);
    c.bind("CylinderShell", fem::run_shell);
    c.bind("Prescribe", fem::run_prescribe);
    c.bind("MergePrescribed", fem::run_merge);
    c.bind("PrismsFromScan", fem::run_scan_prisms);
    c.bind("SampleField", fem::run_sample);
    c.bind("SolveElastic", fem::run_solve);
    c.bind("HeadPhantom", imaging::run_phantom);
    c.bind("ReadVolume", imaging::run_read_volume);
    c.bind("Resample", imaging::run_resample);
    c.bind("AlignHead", imaging::run_align_head);
    c.bind("CleanCt", imaging::run_clean);
    c.bind("WriteVolume", imaging::run_write_volume);
    c.bind("Histogram", imaging::run_histogram);
    c.bind("Segment", imaging::run_segment);
    c.bind("IsoSurface", imaging::run_iso);
    c.bind("RangeScan", imaging::run_range_scan);
    c.bind("ReadRangeImage", imaging::run_range_image);
    c.bind("ReadMesh", mesh::run_read);
    c.bind("WriteMesh", mesh::run_write);
    c.bind("WriteModel", mesh::run_write_model);
    c.bind("Decimate", mesh::run_decimate);
    c.bind("SurfaceDistance", mesh::run_distance);
    c.bind("NodalDerivatives", mesh::run_derivatives);
    c.bind("CropMesh", mesh::run_crop);
    c.bind("ProjectToSkull", model_mesh::run_project);
    c.bind("PrismsFromMeshes", model_mesh::run_layers);
    c.bind("SubsampleC1", model_mesh::run_c1);
    c.bind("PlanBasis", plan_basis::run_basis);
    c.bind("ApplyPlanBasis", plan_basis::run_apply);
    c.bind("ReadLandmarks", registration::run_read);
    c.bind("WriteLandmarks", registration::run_write_landmarks);
    c.bind("MoveLandmarks", registration::run_move_landmarks);
    c.bind("RegisterLandmarks", registration::run_register);
    c.bind("IcpRefine", registration::run_icp);
    c.bind("TransformMesh", registration::run_apply);
    c.bind("WarpVolume", registration::run_warp);
    c.bind("RigidMove", registration::run_rigid);
    c.bind("RenderPng", render::run_render);
    c.bind("OrientOutward", scan_model::run_orient);
    c.bind("HoldMasked", scan_model::run_hold);
    c.bind("HeightFieldPng", surgery::run_png);
    c.bind("PhantomMasks", surgery::run_masks);
    c.bind("LandmarkMasks", surgery::run_landmark_masks);
    c.bind("PrescribeMasked", surgery::run_masked);
    c.bind("HoldScanCut", surgery::run_scan_cut);
    c.bind("MaskFromPng", surgery::run_mask_png);
    c.bind("AutoLandmarks", landmarks::run_auto_landmarks);
    c.bind("SurgicalPlan", surgery::run_plan);
    c.bind("Constant", util::run_constant);
    c.bind("Math", util::run_math);
    c.bind("Delay", util::run_delay);
    c.bind("CollectScalars", util::run_collect);
}
