//! The decomposition of the scaled identification Jacobian and what is read from it:
//! singular values and vectors (eigen path or faer's SVD, [`EIGEN_MAX_CONDITION`]),
//! the rank check that refuses undetermined directions or truncates them, the
//! covariance over the kept directions, and the unit-RMS singular values of the
//! observability indices.

use faer::MatRef;

use super::{IdentifyOptions, System, eigenvalues, normal};
use crate::error::{CoreError, Result};
use crate::params::ParamId;

/// Singular values and vectors of the scaled Jacobian: column scales, U (3n × m), s,
/// V (m × m), all column-major.
pub(super) struct ScaledSvd {
    pub(super) scale: Vec<f64>,
    /// How the projections Uᵀe are formed.
    pub(super) left: Left,
    pub(super) s: Vec<f64>,
    pub(super) v: Vec<f64>,
    /// Columns that are identically zero (parameter with no effect at all).
    pub(super) dead: Vec<usize>,
}

/// The left side of the SVD: U itself (3n × m, column-major), or the scaled Jacobian
/// whose products with V give U·S (the eigen path never forms U).
pub(super) enum Left {
    U(Vec<f64>),
    Scaled(crate::simd::Aligned),
}

impl ScaledSvd {
    /// Uᵀe for the weighted residuals `e`: one value per singular direction (0 for a zero
    /// singular value).
    pub(super) fn ute(&self, e: &[f64]) -> Vec<f64> {
        let (rows, m) = (e.len(), self.s.len());
        match &self.left {
            Left::U(u) => (0..m)
                .map(|c| (0..rows).map(|r| u[c * rows + r] * e[r]).sum())
                .collect(),
            Left::Scaled(js) => {
                // uₖ = J vₖ / sₖ, so uₖᵀe = vₖᵀ (Jᵀe) / sₖ.
                let jte: Vec<f64> = (0..m)
                    .map(|k| (0..rows).map(|r| js[k * rows + r] * e[r]).sum())
                    .collect();
                (0..m)
                    .map(|c| {
                        if self.s[c] > 0.0 {
                            (0..m).map(|k| self.v[c * m + k] * jte[k]).sum::<f64>() / self.s[c]
                        } else {
                            0.0
                        }
                    })
                    .collect()
            }
        }
    }

    /// The largest singular value.
    pub(super) fn smax(&self) -> f64 {
        self.s.iter().copied().fold(0.0, f64::max)
    }
}

/// Condition number (σmax / σmin of the scaled Jacobian) up to which the singular values
/// and vectors are taken from the eigen-decomposition of JᵀJ: its eigenvalues carry an
/// absolute error of ~ε·σmax², so σmin comes out to a relative ~ε·cond² ≤ 1e-8 there.
/// Worse-conditioned (near rank-deficient) systems get faer's SVD of J itself, which
/// resolves singular values down to ε·σmax and so tells an unobservable direction
/// reliably.
pub const EIGEN_MAX_CONDITION: f64 = 1e4;

/// Singular values (descending) and right singular vectors (column-major, m × m) of the
/// column-major `rows × m` matrix `js` from the eigen-decomposition of `jsᵀjs`, or None
/// if the matrix is too ill-conditioned for it (see [`EIGEN_MAX_CONDITION`]).
pub(super) fn svd_by_eigen(js: &[f64], rows: usize, m: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut g = vec![0.0; m * m];
    normal::gram_into(js, rows, m, None, &mut g);
    svd_of_gram(g, m)
}

/// [`svd_by_eigen`] from the Gram matrix `g = jsᵀjs` (m × m) itself.
pub(super) fn svd_of_gram(g: Vec<f64>, m: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let eig = nalgebra::linalg::SymmetricEigen::new(nalgebra::DMatrix::from_vec(m, m, g));
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let lmax = eig.eigenvalues[order[0]];
    let lmin = eig.eigenvalues[order[m - 1]];
    if !(lmax > 0.0 && lmin > 0.0 && lmax / lmin <= EIGEN_MAX_CONDITION * EIGEN_MAX_CONDITION) {
        return None;
    }
    let s = order.iter().map(|&k| eig.eigenvalues[k].sqrt()).collect();
    let mut v = vec![0.0; m * m];
    for (c, &k) in order.iter().enumerate() {
        for r in 0..m {
            v[c * m + r] = eig.eigenvectors[(r, k)];
        }
    }
    Some((s, v))
}

/// faer's thin SVD of the column-major `rows × m` matrix `js`: U, s, V column-major.
pub(super) fn svd_by_faer(
    js: &[f64],
    rows: usize,
    m: usize,
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let a = MatRef::from_column_major_slice(js, rows, m);
    let svd = a.thin_svd().map_err(|e| CoreError::Numerical {
        what: format!("SVD did not converge ({e:?})"),
    })?;
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let mut uu = vec![0.0; rows * m];
    let mut vv = vec![0.0; m * m];
    let mut ss = vec![0.0; m];
    for c in 0..m {
        ss[c] = s[c];
        for r in 0..rows {
            uu[c * rows + r] = u[(r, c)];
        }
        for r in 0..m {
            vv[c * m + r] = v[(r, c)];
        }
    }
    Ok((uu, ss, vv))
}

/// `sys.j` with column `c` divided by `scale[c]`; an error if anything is not finite.
pub(super) fn scaled_columns(sys: &System, scale: &[f64]) -> Result<crate::simd::Aligned> {
    let rows = sys.rows;
    let mut js = sys.j.clone();
    for (c, s) in scale.iter().enumerate() {
        for x in &mut js[c * rows..(c + 1) * rows] {
            *x /= s;
        }
    }
    if js.iter().any(|x| !x.is_finite()) {
        return Err(CoreError::Numerical {
            what: "the identification Jacobian has non-finite entries".into(),
        });
    }
    Ok(js)
}

/// The decomposition of the Jacobian with columns divided by the physical `scale`
/// (module docs): eigen path when well conditioned, faer's SVD otherwise. `gram`: the
/// Gram matrix of exactly those columns if already formed (a normal-equation step's).
pub(super) fn scaled_svd(
    sys: &System,
    physical: &[f64],
    gram: Option<&[f64]>,
) -> Result<ScaledSvd> {
    let (rows, m) = (sys.rows, sys.m);
    let norms: Vec<f64> = (0..m).map(|c| sys.column_norm(c) / physical[c]).collect();
    let max_norm = norms.iter().copied().fold(0.0, f64::max).max(1e-300);
    let dead: Vec<usize> = (0..m).filter(|&c| norms[c] <= 1e-14 * max_norm).collect();
    // A dead column keeps scale 1: it is zero whatever its scale, and 1 keeps it finite.
    let scale: Vec<f64> = (0..m)
        .map(|c| if dead.contains(&c) { 1.0 } else { physical[c] })
        .collect();
    let js = scaled_columns(sys, &scale)?;
    let eigen = match gram {
        Some(g) if dead.is_empty() => svd_of_gram(g.to_vec(), m),
        _ if dead.is_empty() => svd_by_eigen(&js, rows, m),
        _ => None,
    };
    if let Some((s, v)) = eigen {
        return Ok(ScaledSvd {
            scale,
            left: Left::Scaled(js),
            s,
            v,
            dead,
        });
    }
    let (u, s, v) = svd_by_faer(&js, rows, m)?;
    Ok(ScaledSvd {
        scale,
        left: Left::U(u),
        s,
        v,
        dead,
    })
}

/// Singular values (descending) of the Jacobian with unit-RMS columns (‖J_j‖/√n): the
/// scaling of the observability indices and of DETMAX, reported for comparison with them.
/// `known`: a Gram matrix of the same Jacobian already formed and the column scales it
/// was formed with (rescaled here instead of formed again).
pub(super) fn rms_singular_values(
    sys: &System,
    n_obs: usize,
    known: Option<(&[f64], &[f64])>,
) -> Result<Vec<f64>> {
    let (rows, m) = (sys.rows, sys.m);
    let sq = (n_obs.max(1) as f64).sqrt();
    // A known Gram matrix holds the column norms on its diagonal (‖J_c‖ = √N_cc · by_c).
    let norms: Vec<f64> = match known {
        Some((gram, by)) => (0..m).map(|c| gram[c * m + c].sqrt() * by[c]).collect(),
        None => (0..m).map(|c| sys.column_norm(c)).collect(),
    };
    let max_norm = norms.iter().copied().fold(0.0, f64::max).max(1e-300);
    let scale: Vec<f64> = norms
        .iter()
        .map(|&n| if n > 1e-14 * max_norm { n / sq } else { 1.0 })
        .collect();
    let mut g = vec![0.0; m * m];
    match known {
        Some((gram, by)) => {
            // One division a column, not an entry.
            let f: Vec<f64> = by.iter().zip(&scale).map(|(b, s)| b / s).collect();
            for a in 0..m {
                for b in 0..m {
                    g[a * m + b] = gram[a * m + b] * f[a] * f[b];
                }
            }
        }
        None => normal::gram_into(&scaled_columns(sys, &scale)?, rows, m, None, &mut g),
    }
    // Only the values: no eigenvectors to accumulate.
    let Some(mut ev) = eigenvalues::symmetric_eigenvalues(&mut g, m) else {
        return singular_values_by_svd(sys, &scale);
    };
    ev.sort_by(|x, y| y.total_cmp(x));
    if let (Some(&lmax), Some(&lmin)) = (ev.first(), ev.last())
        && lmax > 0.0
        && lmin > 0.0
        && lmax / lmin <= EIGEN_MAX_CONDITION * EIGEN_MAX_CONDITION
    {
        return Ok(ev.iter().map(|l| l.sqrt()).collect());
    }
    singular_values_by_svd(sys, &scale)
}

/// Singular values (descending) of `sys.j` with columns divided by `scale`, from faer's
/// SVD of the matrix itself: where the Gram matrix's eigenvalues cannot resolve them.
pub(super) fn singular_values_by_svd(sys: &System, scale: &[f64]) -> Result<Vec<f64>> {
    let js = scaled_columns(sys, scale)?;
    MatRef::from_column_major_slice(&js, sys.rows, sys.m)
        .singular_values()
        .map_err(|e| CoreError::Numerical {
            what: format!("SVD did not converge ({e:?})"),
        })
}

/// The parameters of singular direction `c` (share ≥ 0.1 of the unit vector), largest first.
pub(super) fn direction_names(svd: &ScaledSvd, params: &[ParamId], c: usize) -> Vec<String> {
    let m = params.len();
    let mut comp: Vec<(f64, usize)> = (0..m).map(|k| (svd.v[c * m + k].abs(), k)).collect();
    comp.sort_by(|a, b| b.0.total_cmp(&a.0));
    comp.iter()
        .filter(|(v, _)| *v >= 0.1)
        .map(|(_, k)| params[*k].name().to_string())
        .collect()
}

/// Indices of the undetermined directions (module docs): numerically null
/// (s ≤ `rank_tolerance`·s_max) or with an a-priori σ 1/s above `max_std_mm`.
pub(super) fn null_directions(svd: &ScaledSvd, opts: &IdentifyOptions) -> Vec<usize> {
    let smax = svd.smax();
    (0..svd.s.len())
        .filter(|&c| {
            let s = svd.s[c];
            s <= opts.rank_tolerance * smax || s * opts.max_std_mm < 1.0
        })
        .collect()
}

/// Covariance of the scaled parameters, var · V S⁻² Vᵀ over the kept directions
/// (row-major m × m).
pub(super) fn covariance(svd: &ScaledSvd, null: &[usize], var: f64) -> Vec<f64> {
    let m = svd.s.len();
    let mut cov = vec![0.0; m * m];
    for c in (0..m).filter(|c| !null.contains(c)) {
        let w = var / (svd.s[c] * svd.s[c]);
        for a in 0..m {
            let va = svd.v[c * m + a];
            for b in 0..m {
                cov[a * m + b] += w * va * svd.v[c * m + b];
            }
        }
    }
    cov
}

/// Refuse (or, with `truncate`, record in `truncated`) undetermined directions; returns
/// their indices.
pub(super) fn rank_check(
    svd: &ScaledSvd,
    params: &[ParamId],
    opts: &IdentifyOptions,
    truncated: &mut Vec<Vec<String>>,
) -> Result<Vec<usize>> {
    let null = null_directions(svd, opts);
    if null.is_empty() && svd.dead.is_empty() {
        return Ok(null);
    }
    let names = undetermined_names(svd, params, &null);
    if !opts.truncate {
        let mut flat: Vec<String> = Vec::new();
        for n in names.into_iter().flatten() {
            if !flat.contains(&n) {
                flat.push(n);
            }
        }
        return Err(CoreError::RankDeficient {
            unidentifiable: flat,
        });
    }
    // Every direction dropped on the way is listed, once (a direction near the bound
    // may be dropped at one linearisation and not at another).
    for d in names {
        if !truncated.contains(&d) {
            truncated.push(d);
        }
    }
    Ok(null)
}

/// The parameters of each undetermined direction: dead columns first, then the `null`
/// directions; directions over the same parameters (several dropped directions of one
/// group) once.
pub(super) fn undetermined_names(
    svd: &ScaledSvd,
    params: &[ParamId],
    null: &[usize],
) -> Vec<Vec<String>> {
    let mut names: Vec<Vec<String>> = svd
        .dead
        .iter()
        .map(|&k| vec![params[k].name().to_string()])
        .collect();
    for &c in null {
        let d = direction_names(svd, params, c);
        let mut key = d.clone();
        key.sort();
        let seen = names.iter().any(|n| {
            let mut k = n.clone();
            k.sort();
            k == key
        });
        if !seen {
            names.push(d);
        }
    }
    names
}
