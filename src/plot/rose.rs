//! The rose diagram of contact normals: their density per solid angle against the angle θ
//! from the vertical (z), drawn as wedges in a vertical plane and mirrored into its four
//! quadrants (a normal n and −n are one contact, and the density is averaged over the
//! azimuth), beside the isotropic circle of radius 1 and what the fabric tensor predicts
//! (1 + a_c : n⊗n, [`crate::analysis::fabric::orientation_of_tensor`]). A bed whose contacts
//! carry its weight shows lobes along z; a sheared packing, lobes tilted off the axes — which
//! this view, averaged over the azimuth, does not show (the tensors' principal axes do).

use super::{render_files, Table, PALETTE, TITLE_HEIGHT};
use anyhow::{Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// One bin of the diagram: θ from the vertical (radians), the measured density and the fabric's
/// prediction over it (each over the isotropic density).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoseBin {
    pub theta_lo: f64,
    pub theta_hi: f64,
    pub density: f64,
    pub fabric: f64,
}

/// What a rose diagram shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Rose {
    pub stem: String,
    pub title: String,
    pub bins: Vec<RoseBin>,
    /// A line under the title: what the density averages.
    pub about: String,
}

/// The rose of an analysis' `contact_orientation.csv` (`granpack analyse --fabric … --out`):
/// each bin's density and prediction averaged over the frames that have contacts (`None`
/// when none has).
pub fn rose_chart(csv: &Path, title: &str) -> Result<Option<Rose>> {
    let t = Table::read(csv)?;
    let col = |name: &str| {
        t.column(name)
            .with_context(|| format!("{}: no column {name}", csv.display()))
    };
    let (fc, lo, hi, dc, pc) = (
        col("frame")?,
        col("theta_lo_deg")?,
        col("theta_hi_deg")?,
        col("density")?,
        col("fabric_prediction")?,
    );
    let mut bins: Vec<(RoseBin, usize)> = Vec::new();
    let mut frames = std::collections::BTreeSet::new();
    for row in &t.rows {
        let v = |c: usize| row[c].parse::<f64>().ok().filter(|x| x.is_finite());
        let (Some(a), Some(b), Some(d), Some(p)) = (v(lo), v(hi), v(dc), v(pc)) else {
            continue;
        };
        frames.insert(row[fc].clone());
        let (a, b) = (a.to_radians(), b.to_radians());
        match bins
            .iter_mut()
            .find(|(r, _)| r.theta_lo == a && r.theta_hi == b)
        {
            Some((r, n)) => {
                r.density += d;
                r.fabric += p;
                *n += 1;
            }
            None => bins.push((
                RoseBin {
                    theta_lo: a,
                    theta_hi: b,
                    density: d,
                    fabric: p,
                },
                1,
            )),
        }
    }
    if bins.is_empty() {
        return Ok(None);
    }
    let bins = bins
        .into_iter()
        .map(|(r, n)| RoseBin {
            density: r.density / n as f64,
            fabric: r.fabric / n as f64,
            ..r
        })
        .collect();
    Ok(Some(Rose {
        stem: "contact_rose".into(),
        title: title.to_string(),
        bins,
        about: format!(
            "mean of {} frame(s); 1 = isotropic (grey circle); line: 1 + a_c:nn",
            frames.len()
        ),
    }))
}

/// Draws `rose` as `<dir>/<stem>.png` and `.svg`, each written under a temporary name first.
pub fn render_rose(rose: &Rose, dir: &Path) -> Result<[PathBuf; 2]> {
    render_files(
        (&rose.stem, &rose.title, (1000, 1060)),
        dir,
        |a| draw(rose, a),
        |a| draw(rose, a),
    )
}

/// The four mirror images of the point at angle `theta` from the vertical and radius `r`.
fn mirrored(theta: f64, r: f64) -> [(f64, f64); 4] {
    let (x, y) = (r * theta.sin(), r * theta.cos());
    [(x, y), (-x, y), (x, -y), (-x, -y)]
}

fn draw<DB: DrawingBackend>(
    rose: &Rose,
    root: DrawingArea<DB, plotters::coord::Shift>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("{e:?}");
    root.fill(&WHITE).map_err(e)?;
    let (title_area, plot_area) = root.split_vertically(TITLE_HEIGHT + 40);
    let (w, _) = title_area.dim_in_pixel();
    let centred = |size| {
        ("sans-serif", size)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top))
    };
    let title = Text::new(rose.title.clone(), (w as i32 / 2, 16), centred(32));
    title_area.draw(&title).map_err(e)?;
    let about = Text::new(rose.about.clone(), (w as i32 / 2, 64), centred(22));
    title_area.draw(&about).map_err(e)?;
    let top = rose
        .bins
        .iter()
        .map(|b| b.density.max(b.fabric))
        .fold(1.0f64, f64::max);
    let r = 1.1 * top;
    let mut c = ChartBuilder::on(&plot_area)
        .margin(30)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(-r..r, -r..r)
        .map_err(e)?;
    c.configure_mesh()
        .disable_mesh()
        .x_desc("horizontal (density over the isotropic one)")
        .y_desc("vertical z")
        .label_style(("sans-serif", 20))
        .axis_desc_style(("sans-serif", 22))
        .draw()
        .map_err(e)?;
    let colour = PALETTE[0];
    for b in &rose.bins {
        let arc: Vec<f64> = (0..=8)
            .map(|k| b.theta_lo + (b.theta_hi - b.theta_lo) * k as f64 / 8.0)
            .collect();
        for q in 0..4 {
            let mut wedge = vec![(0.0, 0.0)];
            wedge.extend(arc.iter().map(|&t| mirrored(t, b.density)[q]));
            c.draw_series(std::iter::once(Polygon::new(
                wedge.clone(),
                colour.mix(0.35),
            )))
            .map_err(e)?;
            c.draw_series(std::iter::once(PathElement::new(
                wedge,
                colour.stroke_width(1),
            )))
            .map_err(e)?;
        }
    }
    let circle: Vec<(f64, f64)> = (0..=120)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 120.0;
            (t.sin(), t.cos())
        })
        .collect();
    c.draw_series(std::iter::once(PathElement::new(
        circle,
        RGBColor(150, 150, 150).stroke_width(2),
    )))
    .map_err(e)?;
    for q in 0..4 {
        // Through each bin's middle, and out to the axes at the outer bins' values, so that
        // the four mirror images join.
        let (Some(first), Some(last)) = (rose.bins.first(), rose.bins.last()) else {
            break;
        };
        let ends = [(first.theta_hi, first.fabric), (last.theta_lo, last.fabric)];
        let middles = rose
            .bins
            .iter()
            .map(|b| (0.5 * (b.theta_lo + b.theta_hi), b.fabric));
        let line: Vec<(f64, f64)> = std::iter::once(ends[0])
            .chain(middles)
            .chain(std::iter::once(ends[1]))
            .map(|(t, r)| mirrored(t, r)[q])
            .collect();
        c.draw_series(std::iter::once(PathElement::new(
            line,
            BLACK.stroke_width(3),
        )))
        .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
