//! The filled part of a poured bed: from its floor to its free surface less a margin.
//!
//! A poured bed fills its container only up to a rough free surface; densities over the
//! container's box describe the empty space above it too. The bed is taken as the part of the
//! box from the floor to the free surface less a margin (2 d by default), so that the loose
//! top layers are left out.
//!
//! **The floor** is the lowest sphere bottom, min(z_i − r_i): a LAMMPS box often reaches below
//! its floor wall (`examples/pour`'s box starts half a diameter under the floor), and the
//! space no centre can reach would count as empty volume.
//!
//! **The free surface's height** is the median over columns of the highest sphere top: the
//! plane across the axis is cut into square columns 2 d wide, each column's highest
//! z_i + r_i is taken, and the median of these over the columns that hold a sphere is the
//! surface. A median ignores the few spheres still bouncing above a bed and the columns cut by
//! a curved wall, both of which a maximum or mean would follow.
//!
//! Determinism: the columns and their maxima do not depend on the particles' order, and the
//! median is taken from the sorted column tops.

use crate::frame::Frame;

/// Width of a column, in mean diameters: wide enough that every column of a filled bed holds
/// a sphere in its top layer, narrow enough to follow a tilted surface.
pub const COLUMN_WIDTH_D: f64 = 2.0;

/// The floor of the bed in `frame` along `axis`: the lowest sphere bottom (file units).
pub fn floor(frame: &Frame, axis: usize) -> f64 {
    frame
        .positions
        .iter()
        .zip(frame.radii.iter())
        .fold(f64::INFINITY, |lo, (p, &r)| lo.min(p[axis] - r))
}

/// The height of the free surface of the bed in `frame` along `axis` (file units), by the
/// median column top (module doc); `d` is the mean diameter.
pub fn free_surface(frame: &Frame, axis: usize, d: f64) -> Result<f64, String> {
    if frame.is_empty() {
        return Err("a bed region needs particles".into());
    }
    let across: Vec<usize> = (0..3).filter(|&a| a != axis).collect();
    let b = &frame.simbox;
    let width = COLUMN_WIDTH_D * d;
    let cells = |a: usize| (((b.hi[a] - b.lo[a]) / width).ceil() as usize).max(1);
    let (nu, nv) = (cells(across[0]), cells(across[1]));
    let mut tops = vec![f64::NEG_INFINITY; nu * nv];
    for (p, &r) in frame.positions.iter().zip(frame.radii.iter()) {
        let col =
            |a: usize, n: usize| (((p[a] - b.lo[a]) / width).floor().max(0.0) as usize).min(n - 1);
        let k = col(across[0], nu) * nv + col(across[1], nv);
        tops[k] = tops[k].max(p[axis] + r);
    }
    let mut filled: Vec<f64> = tops.into_iter().filter(|t| t.is_finite()).collect();
    filled.sort_by(f64::total_cmp);
    Ok(filled[filled.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::SimBox;

    #[test]
    fn the_surface_is_the_median_column_top_whatever_the_strays_and_order() {
        // A flat layer of spheres (r 0.5) with tops at 3.0 over a 10 × 10 floor, one stray at
        // 9.5 and one sunken column.
        let mut x = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let z = if (i, j) == (0, 0) { 1.0 } else { 2.5 };
                x.push([i as f64 + 0.5, j as f64 + 0.5, z]);
            }
        }
        x.push([5.2, 5.2, 9.0]);
        let b = SimBox::new([0.0; 3], [10.0, 10.0, 12.0], [true, true, false]);
        let n = x.len();
        let f = Frame::new(b.clone(), x.clone(), vec![0.5; n]);
        assert_eq!(free_surface(&f, 2, 1.0).unwrap(), 3.0);
        assert_eq!(floor(&f, 2), 0.5);
        x.reverse();
        let f = Frame::new(b, x, vec![0.5; n]);
        assert_eq!(free_surface(&f, 2, 1.0).unwrap(), 3.0);
    }
}
