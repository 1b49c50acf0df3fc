"""Writes NIfTI-1 files with awkward headers and records nibabel's affine for each.

Usage: python3 nifti_cases.py OUT_DIR  ->  OUT_DIR/case_*.nii and OUT_DIR/cases.json

Each file holds int16 voxels numbered 0, 1, 2, ... in file order (x fastest), so a reader's
volume can be checked voxel by voxel against nibabel's voxel-to-world affine. Headers are
written as raw bytes, so nibabel's own write-time fixes do not hide the quirks; nibabel then
loads each file as a user would (its load-time checks fix what they fix).
"""
import json
import sys
from pathlib import Path

import nibabel as nib
import numpy as np

SHAPE = (3, 4, 5)


def header(pixdim, qform_code=0, sform_code=0, quat=(0.0, 0.0, 0.0), qoff=(0.0, 0.0, 0.0), srows=None):
    h = nib.Nifti1Header()
    h.set_data_shape(SHAPE)
    h.set_data_dtype(np.int16)
    h["pixdim"][:4] = pixdim
    h["qform_code"] = qform_code
    h["sform_code"] = sform_code
    h["quatern_b"], h["quatern_c"], h["quatern_d"] = quat
    h["qoffset_x"], h["qoffset_y"], h["qoffset_z"] = qoff
    h["xyzt_units"] = 2
    if srows is not None:
        h["srow_x"], h["srow_y"], h["srow_z"] = srows
    h["vox_offset"] = 352
    return h


CASES = {
    "qform_identity": header([1, 2, 3, 4], qform_code=1, qoff=(10, -5, 2)),
    "qform_negative_pixdim": header([1, -2, 3, 4], qform_code=1),
    "qform_qfac_minus_one": header([-1, 2, 3, 4], qform_code=1),
    "qform_qfac_zero": header([0, 2, 3, 4], qform_code=1),
    "qform_rot_z_180": header([1, 2, 3, 4], qform_code=1, quat=(0, 0, 1), qoff=(1, 2, 3)),
    "qform_rot_x_90": header([1, 2, 3, 4], qform_code=1, quat=(np.sqrt(0.5), 0, 0)),
    "sform_over_qform": header(
        [1, 2, 3, 4],
        qform_code=1,
        sform_code=2,
        srows=([-2, 0, 0, 5], [0, 0, 3, -1], [0, 4, 0, 7]),
    ),
    "sform_only_lps_like": header([1, 1, 1, 1], sform_code=1, srows=([-1.5, 0, 0, 0], [0, -1.5, 0, 0], [0, 0, 2, 0])),
    "no_orientation": header([1, 2, 3, 4]),
    "no_orientation_negative_pixdim": header([1, -2, 3, 4]),
}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    data = np.arange(np.prod(SHAPE), dtype="<i2").reshape(SHAPE, order="F")
    records = []
    for name, h in CASES.items():
        path = out / f"case_{name}.nii"
        block = h.binaryblock
        path.write_bytes(block + b"\0" * (352 - len(block)) + data.tobytes(order="F"))
        img = nib.load(str(path))
        records.append({"file": path.name, "affine_ras": img.affine.tolist(), "shape": list(SHAPE)})
    (out / "cases.json").write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
