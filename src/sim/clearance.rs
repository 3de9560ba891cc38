//! Random sequential addition's clash test: the spheres placed so far on a coarse grid of a
//! periodic cube (the growth's initial state and a pour's insertion batches share it).

/// Spheres placed so far in a periodic cube, on a coarse grid, for random sequential addition:
/// cells at least `cell_min_m` wide (the largest contact distance), at most about two per
/// sphere, so that a clash test looks at the 27 cells around a candidate.
pub struct ClearanceGrid {
    edge: f64,
    nc: usize,
    cells: Vec<Vec<u32>>,
    points: Vec<[f64; 3]>,
    radii: Vec<f64>,
}

impl ClearanceGrid {
    pub fn new(edge: f64, cell_min_m: f64, expected: usize) -> Self {
        let nc = ((edge / cell_min_m).floor() as usize)
            .min((2.0 * expected as f64).cbrt().ceil() as usize)
            .max(1);
        ClearanceGrid {
            edge,
            nc,
            cells: vec![Vec::new(); nc * nc * nc],
            points: Vec::new(),
            radii: Vec::new(),
        }
    }

    /// Spheres placed so far.
    pub fn placed(&self) -> usize {
        self.points.len()
    }

    fn cell_of(&self, p: &[f64; 3]) -> [usize; 3] {
        let (edge, nc) = (self.edge, self.nc);
        p.map(|x| {
            let x = x - edge * (x / edge).floor();
            ((x / edge * nc as f64) as usize).min(nc - 1)
        })
    }

    /// Whether spheres at `p` and `q` with contact distance `contact` overlap or touch
    /// (minimum image). r_i + r_j = 2r exactly for equal radii, the test growth scenes always had.
    fn overlaps(&self, p: &[f64; 3], q: &[f64; 3], contact: f64) -> bool {
        let mut s = 0.0;
        for a in 0..3 {
            let mut dx = (p[a] - q[a]).abs();
            if dx > 0.5 * self.edge {
                dx = self.edge - dx;
            }
            s += dx * dx;
        }
        s <= contact * contact
    }

    /// Whether a sphere of radius `r` at `p` would overlap one placed.
    pub fn clashes(&self, p: &[f64; 3], r: f64) -> bool {
        let nc = self.nc;
        if nc < 3 {
            return self
                .points
                .iter()
                .zip(&self.radii)
                .any(|(q, &rj)| self.overlaps(p, q, r + rj));
        }
        let c = self.cell_of(p);
        for ox in [nc - 1, 0, 1] {
            for oy in [nc - 1, 0, 1] {
                for oz in [nc - 1, 0, 1] {
                    let cell = (((c[0] + ox) % nc) * nc + (c[1] + oy) % nc) * nc + (c[2] + oz) % nc;
                    if self.cells[cell].iter().any(|&j| {
                        let j = j as usize;
                        self.overlaps(p, &self.points[j], r + self.radii[j])
                    }) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// The centres placed, in the order they were added.
    pub fn into_points(self) -> Vec<[f64; 3]> {
        self.points
    }

    pub fn add(&mut self, p: [f64; 3], r: f64) {
        let c = self.cell_of(&p);
        let nc = self.nc;
        self.cells[(c[0] * nc + c[1]) * nc + c[2]].push(self.points.len() as u32);
        self.points.push(p);
        self.radii.push(r);
    }
}
