//! Projections of a tube for drawing: the external and internal ellipsoids of one sample
//! projected onto 2 or 3 coordinates (world coordinates), and the boundary of the projected
//! outer set, the intersection of the projected externals.
//!
//! The projection of an intersection lies inside the intersection of the projections, so the
//! drawn outer set is still outer; the projected internals are inside the projected reach set.

use super::ReachTube;
use crate::ellipsoid::Ellipsoid;
use crate::error::{Error, ErrorCode, Result};
use crate::linalg::Vector;

/// Most boundary points of one outline.
pub const MAX_OUTLINE_POINTS: usize = 100_000;

/// One sample's sets projected onto chosen coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedSample {
    /// The coordinates projected onto, in order.
    pub axes: Vec<usize>,
    /// Projected external ellipsoids, one per direction (their intersection is outer).
    pub external: Vec<Ellipsoid>,
    /// Projected internal ellipsoids, one per direction (their union is inner).
    pub internal: Vec<Ellipsoid>,
}

/// Projects sample `k` of `tube` onto `axes`, shifting centres by `offset` (the steady
/// trajectory `x*(t_k)` for world coordinates; zeros for deviation coordinates).
pub fn project_sample(
    tube: &ReachTube,
    k: usize,
    axes: &[usize],
    offset: &Vector,
) -> Result<ProjectedSample> {
    if k >= tube.sample_count() {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("sample {k} is beyond the last sample {}", tube.grid.samples),
        ));
    }
    if offset.len() != tube.n {
        return Err(Error::new(ErrorCode::DimensionMismatch, "the offset must have the state dimension"));
    }
    let project =
        |e: Ellipsoid| Ellipsoid::from_parts_unchecked(e.center() + offset, e.shape().clone()).project(axes);
    let external =
        (0..tube.direction_count).map(|d| project(tube.external_ellipsoid(d, k))).collect::<Result<_>>()?;
    let internal =
        (0..tube.direction_count).map(|d| project(tube.internal_ellipsoid(d, k))).collect::<Result<_>>()?;
    Ok(ProjectedSample { axes: axes.to_vec(), external, internal })
}

/// `points` boundary points of the intersection of 2-D ellipses sharing one centre (the
/// projected outer set), counter-clockwise from angle 0. The intersection is star-shaped about
/// the centre, so along each ray the boundary is at the least radial extent of the ellipses.
pub fn outer_outline_2d(ellipses: &[Ellipsoid], points: usize) -> Result<Vec<[f64; 2]>> {
    let Some(first) = ellipses.first() else {
        return Err(Error::new(ErrorCode::OutOfRange, "an outline needs at least one ellipse"));
    };
    if !(3..=MAX_OUTLINE_POINTS).contains(&points) {
        return Err(Error::new(
            ErrorCode::OutOfRange,
            format!("points must be in 3..={MAX_OUTLINE_POINTS}, got {points}"),
        ));
    }
    let c = first.center();
    let same_centre = |e: &Ellipsoid| {
        e.dim() == 2
            && (e.center() - c).norm() <= 1e-12 * (1.0 + c.norm() + e.shape().trace().max(0.0).sqrt())
    };
    if first.dim() != 2 || !ellipses.iter().all(same_centre) {
        return Err(Error::new(
            ErrorCode::DimensionMismatch,
            "the outline needs 2-D ellipses with one common centre",
        ));
    }
    let shapes: Vec<Shape2> = ellipses
        .iter()
        .map(|e| {
            let m = e.shape();
            [m[(0, 0)], m[(1, 0)], m[(0, 1)], m[(1, 1)]]
        })
        .collect();
    Ok(outline_of_shapes([c[0], c[1]], &shapes, &outline_rays(points)))
}

/// A centred 2x2 shape, column-major: `[m00, m10, m01, m11]`.
pub type Shape2 = [f64; 4];

/// The unit directions of an outline's `points` rays, counter-clockwise from angle 0 (the same
/// for every sample of a drawing).
pub fn outline_rays(points: usize) -> Vec<[f64; 2]> {
    (0..points)
        .map(|i| {
            let theta = std::f64::consts::TAU * i as f64 / points as f64;
            [theta.cos(), theta.sin()]
        })
        .collect()
}

/// The boundary of the intersection of the ellipses `E(centre, M)`, `M` in `shapes`, along
/// each of `rays`: the least radial extent ([`outer_outline_2d`] without its checks).
pub fn outline_of_shapes(centre: [f64; 2], shapes: &[Shape2], rays: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let radial: Vec<Radial> = shapes.iter().map(Radial::new).collect();
    rays.iter()
        .map(|&u| {
            // The root of the least square: sqrt is increasing and correctly rounded, so this
            // is the least extent, bit for bit, for one root per ray instead of one per shape.
            // Squares whose root is NaN (NaN, negative) are skipped, as `f64::min` skipped the
            // roots; a plain comparison, not `f64::min`, which is a call to `fmin` in wasm.
            let mut least = f64::INFINITY;
            for m in &radial {
                let e = m.squared_extent(u);
                if e >= 0.0 && e < least {
                    least = e;
                }
            }
            let r = least.sqrt();
            [centre[0] + r * u[0], centre[1] + r * u[1]]
        })
        .collect()
}

/// A 2x2 PSD shape `M` prepared for [`Radial::extent`] along many rays (its determinant and
/// rank test once, not per ray).
struct Radial {
    a: f64,
    b: f64,
    d: f64,
    det: f64,
    scale: f64,
    regular: bool,
}

impl Radial {
    fn new(m: &Shape2) -> Self {
        let (a, b, d) = (m[0], 0.5 * (m[2] + m[1]), m[3]);
        let det = a * d - b * b;
        let scale = (a + d).max(0.0);
        Radial { a, b, d, det, scale, regular: det > 1e-14 * scale * scale }
    }

    /// The square of the largest `t` with `t u` in `E(0, M)` for unit `u`: `det M / u' adj(M) u`
    /// when `M` is regular; along the segment (rank one) `u' M u`, elsewhere 0.
    fn squared_extent(&self, u: [f64; 2]) -> f64 {
        let Radial { a, b, d, det, scale, regular } = *self;
        if regular {
            let adj = d * u[0] * u[0] - 2.0 * b * u[0] * u[1] + a * u[1] * u[1];
            return det / adj;
        }
        // Rank at most one: the segment spanned by the column of largest norm.
        let quad = a * u[0] * u[0] + 2.0 * b * u[0] * u[1] + d * u[1] * u[1];
        let along = quad.max(0.0) / scale.max(f64::MIN_POSITIVE);
        if along >= 1.0 - 1e-9 {
            quad.max(0.0)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Mat;

    fn ellipse(a: f64, b: f64, d: f64) -> Ellipsoid {
        Ellipsoid::new(Vector::from_vec(vec![1.0, -2.0]), Mat::from_row_slice(2, 2, &[a, b, b, d])).unwrap()
    }

    #[test]
    fn outline_of_an_intersection_lies_in_every_ellipse_and_touches_one() {
        let sets = [ellipse(4.0, 0.0, 1.0), ellipse(1.0, 0.0, 4.0), ellipse(2.0, 0.9, 2.0)];
        let outline = outer_outline_2d(&sets, 360).unwrap();
        for p in &outline {
            let x = Vector::from_vec(vec![p[0], p[1]]);
            assert!(sets.iter().all(|e| e.contains(&x, 1e-9)));
            let outside = Vector::from_vec(vec![1.0 + (p[0] - 1.0) * 1.001, -2.0 + (p[1] + 2.0) * 1.001]);
            assert!(sets.iter().any(|e| !e.contains(&outside, 1e-9)));
        }
    }

    #[test]
    fn degenerate_ellipses_give_a_segment_or_a_point() {
        let segment = ellipse(4.0, 0.0, 0.0);
        let outline = outer_outline_2d(&[segment], 4).unwrap();
        assert!((outline[0][0] - 3.0).abs() < 1e-12 && (outline[2][0] + 1.0).abs() < 1e-12);
        assert!((outline[1][0] - 1.0).abs() < 1e-12 && (outline[1][1] + 2.0).abs() < 1e-12);
        let point = ellipse(0.0, 0.0, 0.0);
        assert!(outer_outline_2d(&[point], 8).unwrap().iter().all(|p| p[0] == 1.0 && p[1] == -2.0));
    }

    #[test]
    fn the_outline_is_the_least_of_the_radial_extents_bit_for_bit() {
        // Regular shapes, one of rank one (a segment) and one that is nothing along most rays.
        let shapes: Vec<Shape2> = vec![
            [4.0, 0.3, 0.3, 1.0],
            [1.0, -0.2, -0.2, 3.5],
            [2.0, 1.9, 1.9, 2.0],
            [3.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0],
        ];
        let rays = outline_rays(97);
        for set in [&shapes[..3], &shapes[..4], &shapes[3..4], &shapes[..]] {
            let outline = outline_of_shapes([1.0, -2.0], set, &rays);
            for (p, &u) in outline.iter().zip(&rays) {
                let least =
                    set.iter().map(|m| Radial::new(m).squared_extent(u).sqrt()).fold(f64::INFINITY, f64::min);
                let expected = [1.0 + least * u[0], -2.0 + least * u[1]];
                assert_eq!(p.map(f64::to_bits), expected.map(f64::to_bits), "ray {u:?}");
            }
        }
    }

    #[test]
    fn bad_outline_requests_are_errors() {
        assert_eq!(outer_outline_2d(&[], 10).unwrap_err().code, ErrorCode::OutOfRange);
        assert_eq!(outer_outline_2d(&[ellipse(1.0, 0.0, 1.0)], 2).unwrap_err().code, ErrorCode::OutOfRange);
        let other = Ellipsoid::new(Vector::zeros(2), Mat::identity(2, 2)).unwrap();
        assert_eq!(
            outer_outline_2d(&[ellipse(1.0, 0.0, 1.0), other], 10).unwrap_err().code,
            ErrorCode::DimensionMismatch
        );
    }
}
