// The real spherical-harmonics basis of 3DGS colours (graphdeco-inria's
// constants and signs, degrees 0-3): one definition for the fast renderer,
// the double-precision reference renderer and the differentiable rasterizer.
// A Gaussian's colour channel c is max(0, sum_j basis_j(d) sh[c][j] + 0.5)
// for the unit view direction d (from the camera centre to the Gaussian).
#pragma once

namespace posecompass::sh {

inline constexpr double kC0 = 0.28209479177387814;
inline constexpr double kC1 = 0.4886025119029199;
inline constexpr double kC2[5] = {1.0925484305920792,
                                  -1.0925484305920792,
                                  0.31539156525252005,
                                  -1.0925484305920792,
                                  0.5462742152960396};
inline constexpr double kC3[7] = {-0.5900435899266435,
                                  2.890611442640554,
                                  -0.4570457994644658,
                                  0.3731763325901154,
                                  -0.4570457994644658,
                                  1.445305721320277,
                                  -0.5900435899266435};

// The (degree + 1)^2 basis values at unit direction (x, y, z), degree 0..3.
inline void Basis(int degree, double x, double y, double z, double* basis) {
  basis[0] = kC0;
  if (degree >= 1) {
    basis[1] = -kC1 * y;
    basis[2] = kC1 * z;
    basis[3] = -kC1 * x;
  }
  if (degree >= 2) {
    const double xx = x * x, yy = y * y, zz = z * z;
    basis[4] = kC2[0] * x * y;
    basis[5] = kC2[1] * y * z;
    basis[6] = kC2[2] * (2 * zz - xx - yy);
    basis[7] = kC2[3] * x * z;
    basis[8] = kC2[4] * (xx - yy);
  }
  if (degree >= 3) {
    const double xx = x * x, yy = y * y, zz = z * z;
    basis[9] = kC3[0] * y * (3 * xx - yy);
    basis[10] = kC3[1] * x * y * z;
    basis[11] = kC3[2] * y * (4 * zz - xx - yy);
    basis[12] = kC3[3] * z * (2 * zz - 3 * xx - 3 * yy);
    basis[13] = kC3[4] * x * (4 * zz - xx - yy);
    basis[14] = kC3[5] * z * (xx - yy);
    basis[15] = kC3[6] * x * (xx - 3 * yy);
  }
}

}  // namespace posecompass::sh
