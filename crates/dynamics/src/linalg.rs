//! Small dense linear algebra on row-major slices, allocation-free.
//!
//! The robots here have a handful of joints, so plain loops over `n x n` row-major slices beat
//! any general-purpose backend and keep the real-time path free of allocation.

/// `out = A x` for a row-major `n x n` matrix `a` (`a.len() == n * n`, `x.len() == out.len() == n`).
pub fn mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (i, o) in out.iter_mut().enumerate().take(n) {
        let row = &a[i * n..(i + 1) * n];
        *o = row.iter().zip(x).map(|(r, v)| r * v).sum();
    }
}

/// In-place Cholesky factorisation `A = L L^T` of a symmetric positive definite row-major
/// `n x n` matrix. On return the lower triangle of `a` holds `L` (the strict upper triangle is
/// left untouched). Returns `false` (and leaves `a` partly overwritten) when a pivot is not
/// strictly positive and finite, i.e. `A` is not numerically positive definite.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    cholesky_min_pivot(a, n) > 0.0
}

/// In-place Cholesky factorisation like [`cholesky_in_place`], returning the smallest pivot
/// `d_j = A_jj - sum_k L_jk^2` (the squared diagonal of `L`; `M = L diag(1) L^T` with
/// `L_jj = sqrt(d_j)`). The factorisation stops at the first pivot that is not strictly
/// positive and finite and returns it (so the result is `<= 0` or NaN iff `A` is not
/// numerically positive definite). `n = 0` gives `+inf`.
pub fn cholesky_min_pivot(a: &mut [f64], n: usize) -> f64 {
    let mut min = f64::INFINITY;
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return d;
        }
        min = min.min(d);
        let ljj = d.sqrt();
        a[j * n + j] = ljj;
        for i in (j + 1)..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / ljj;
        }
    }
    min
}

/// Solves `L L^T x = b` in place (`b` becomes `x`), with `l` the factor written by
/// [`cholesky_in_place`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    // Forward substitution: L y = b.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    // Back substitution: L^T x = y.
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_hand_made_spd_system() {
        // A = B B^T + I with B fixed: SPD by construction.
        let a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.5, 0.6, 1.5, 3.0];
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        mat_vec(&a, &x_true, &mut b);
        let mut l = a;
        assert!(cholesky_in_place(&mut l, 3));
        cholesky_solve(&l, 3, &mut b);
        for (x, t) in b.iter().zip(x_true) {
            assert!((x - t).abs() < 1e-14, "{x} vs {t}");
        }
    }

    #[test]
    fn min_pivot_is_the_schur_complement() {
        // [[4, 2], [2, 5]]: pivots 4 and 5 - 2^2 / 4 = 4.
        let mut a = [4.0, 2.0, 2.0, 5.0];
        assert_eq!(cholesky_min_pivot(&mut a, 2), 4.0);
        // [[1, 1], [1, 1]] is singular: the second pivot is exactly 0.
        let mut a = [1.0, 1.0, 1.0, 1.0];
        assert_eq!(cholesky_min_pivot(&mut a, 2), 0.0);
        // [[1, 2], [2, 1]] is indefinite: the second pivot is 1 - 4 = -3.
        let mut a = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_min_pivot(&mut a, 2), -3.0);
    }

    #[test]
    fn cholesky_rejects_an_indefinite_matrix() {
        let mut a = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut a, 2));
    }
}
