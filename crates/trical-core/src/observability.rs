//! Observability indices O1…O5 of an identification Jacobian (thesis §1, Joubair 2013).
//!
//! All five are functions of the singular values σ1 ≥ … ≥ σm of the *column-scaled*
//! Jacobian (3n rows for n poses, m parameters). Scaling: each column is divided by its
//! root-mean-square over the poses (`‖J_j‖/√n`), so every parameter counts alike whatever
//! its unit and a set of poses is judged by its geometry, not by the units of the model.
//! DETMAX scales by the pool's columns once, so that sets drawn from it compare.

use serde::{Deserialize, Serialize};

/// The five indices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct Observability {
    /// (σ1⋯σm)^{1/m} / √n (Borm and Meng; thesis eq. 4.13) — maximise with stiffness.
    pub O1: f64,
    /// σmin / σmax, the inverse condition number (Driels and Pathre).
    pub O2: f64,
    /// σmin (Nahvi et al.).
    pub O3: f64,
    /// σmin² / σmax, the noise amplification index (Nahvi and Hollerbach).
    pub O4: f64,
    /// 1 / Σ 1/σi (Sun and Hollerbach).
    pub O5: f64,
}

impl Observability {
    /// The indices of singular values `s` (any order) of a Jacobian of `n_poses` poses.
    pub fn from_singular_values(s: &[f64], n_poses: usize) -> Observability {
        let m = s.len().max(1) as f64;
        let smax = s.iter().copied().fold(0.0, f64::max);
        let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
        let smin = if smin.is_finite() { smin } else { 0.0 };
        let log_mean = s.iter().map(|v| v.max(f64::MIN_POSITIVE).ln()).sum::<f64>() / m;
        let o1 = if smin > 0.0 { log_mean.exp() } else { 0.0 } / (n_poses.max(1) as f64).sqrt();
        let inv_sum: f64 = s.iter().map(|v| 1.0 / v).sum();
        Observability {
            O1: o1,
            O2: if smax > 0.0 { smin / smax } else { 0.0 },
            O3: smin,
            O4: if smax > 0.0 { smin * smin / smax } else { 0.0 },
            O5: if inv_sum.is_finite() && inv_sum > 0.0 {
                1.0 / inv_sum
            } else {
                0.0
            },
        }
    }
}

/// The indices of a matrix given row-major (`rows` × `cols`) for `n_poses` poses, from its
/// singular values (faer's SVD); no scaling is applied.
pub fn of_matrix(
    data: &[f64],
    rows: usize,
    cols: usize,
    n_poses: usize,
) -> crate::Result<Observability> {
    if data.len() != rows * cols || rows == 0 || cols == 0 {
        return Err(crate::CoreError::InvalidOption {
            name: "matrix".into(),
            reason: format!("{} values for a {rows} × {cols} matrix", data.len()),
        });
    }
    if data.iter().any(|v| !v.is_finite()) {
        return Err(crate::CoreError::NotFinite {
            what: "observability matrix".into(),
            value: f64::NAN,
        });
    }
    // Row-major rows × cols is column-major cols × rows: the transpose, same singular values.
    let a = faer::MatRef::from_column_major_slice(data, cols, rows);
    let s = a
        .singular_values()
        .map_err(|e| crate::CoreError::Numerical {
            what: format!("SVD ({e:?})"),
        })?;
    Ok(Observability::from_singular_values(&s, n_poses))
}
