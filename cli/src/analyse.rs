use crate::spelling::{say, spelled};
use anyhow::Result;
use clap::Args;
use granpack::analysis::batch::{analyse_files, BatchOptions};
use granpack::analysis::contacts::ContactSettings;
use granpack::analysis::rdf::{Bins, RdfSettings};
use granpack::analysis::region::Region;
use granpack::analysis::settings::{AnalysisSettings, RdfVariable};
use granpack::analysis::steinhardt::{NeighbourRule, SteinhardtSettings};
use granpack::analysis::xi::{SizeClasses, XiSettings};
use granpack::analysis::Length;
use granpack::io::{AtomicFile, FrameSelection, ReadOptions};
use granpack::results::merge::{ShardState, SHARD_FILE};
use granpack::results::summary::{Summary, SummarySettings};
use granpack::results::{
    combined_text, frame_json, frame_text, metrics_csv, particles_header, rdf_json,
    write_particle_rows, write_rdf_rows, write_xi_rows, Layout, RDF_CSV_HEADER, XI_CSV_HEADER,
};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

/// The analysis flags shared by `analyse` and `run`.
#[derive(Args, Debug, Clone)]
pub struct AnalysisOptions {
    /// Upper end of g(r): a length in file units, or in mean diameters with a `d` suffix.
    #[arg(
        long,
        value_name = "LEN",
        default_value = "3d",
        allow_hyphen_values = true
    )]
    rmax: Length,
    /// g(r) bin width (file units or `…d`); rounded so that a whole number of bins fits r_max.
    #[arg(
        long,
        value_name = "LEN",
        default_value = "0.01d",
        conflicts_with = "bins",
        allow_hyphen_values = true
    )]
    dr: Length,
    /// Number of g(r) bins (instead of --dr).
    #[arg(long, value_name = "N")]
    bins: Option<usize>,
    /// g(r) from a random subset of its centres (neighbours from all particles): a fraction in
    /// (0, 1] or a count. Peak, minimum and CN then carry bootstrap standard errors (`*_se`).
    #[arg(long, value_name = "F|COUNT", allow_negative_numbers = true)]
    centres: Option<granpack::analysis::rdf::SampleSize>,
    /// The cheapest --centres share whose stated relative standard errors of peak g(r), CN, Z
    /// and every mean q_l are at most REL (0.01 = 1 %), chosen from a pilot of 2000 centres;
    /// the summary says what it chose.
    #[arg(
        long,
        value_name = "REL",
        conflicts_with = "centres",
        allow_negative_numbers = true
    )]
    fast: Option<f64>,
    /// Seed of the --centres (or --fast) subset (the same seed and file give the same centres).
    #[arg(long, value_name = "SEED", default_value_t = 0)]
    centres_seed: u64,
    /// Arithmetic of g(r)'s pair distances: `f64`; `f32` (offsets from each cell's centre, so
    /// the error does not grow with the box; pairs within f32 rounding of a bin edge are counted
    /// as `f32_edge_pairs`); `f32-exact` (as f32, those pairs re-binned in f64: the f64
    /// histogram, with `f32_changed_pairs`). Bonds are always decided in f64.
    #[arg(long, value_name = "f64|f32|f32-exact", default_value = "f64")]
    sweep_precision: granpack::neighbours::Precision,
    /// g(r) and g(ξ) in a box with walls or in a region: `isotropic` (every particle of the
    /// window a centre, each bin normalised by the window's set covariance: a slab thinner
    /// than 2 r_max still has g(r) to r_max), `guard` (only centres at least r_max inside the
    /// faces) or `none` (every particle a centre, normalised by the window's volume alone: g
    /// falls below 1 toward r_max).
    #[arg(long, value_name = "isotropic|guard|none", default_value = "isotropic")]
    edge: granpack::analysis::rdf::EdgeCorrection,
    /// Relative tolerance of a contact: |r_ij| <= (r_i + r_j)(1 + TOL).
    #[arg(
        long,
        value_name = "TOL",
        default_value_t = 1e-6,
        allow_negative_numbers = true
    )]
    contact_tolerance: f64,
    /// Steinhardt orders l, comma separated.
    #[arg(
        long = "l",
        value_name = "L,…",
        value_delimiter = ',',
        default_value = "4,6"
    )]
    ls: Vec<usize>,
    /// Also compute the normalised third-order invariants ŵ_l (Wigner 3j).
    #[arg(long)]
    w: bool,
    /// Neighbours for the bond order: `auto` (`cutoff:1.2d`, or `cutoff:1.2xi` on a frame
    /// whose radii span more than 1.05:1), `cutoff:<LEN>` (e.g. cutoff:1.2d), `cutoff:<F>xi`
    /// (|r_ij| <= F (r_i + r_j): scales with the pair), `knn:<K>`, `contacts`, `first-min` (cutoff at the frame's first g(r) minimum), or `voronoi`
    /// (face-sharing radical Voronoi neighbours; `voronoi:min_area=F` leaves out faces below
    /// the fraction F of the cell's surface, `voronoi:weighted` weighs each bond by its face's
    /// area (Mickel et al. 2013), both as `voronoi:min_area=F,weighted`).
    #[arg(long, value_name = "RULE", default_value = "auto")]
    neighbours: NeighbourRule,
    /// Restrict every metric to particles whose centres lie in a region (neighbours are taken
    /// from all particles): `box:XLO,XHI,YLO,YHI,ZLO,ZHI`, `cylinder:AXIS,C1,C2,R,LO,HI`
    /// (AXIS x|y|z; C1, C2 in the other two axes in order), `inset:LEN` (farther than LEN
    /// from every non-periodic face) or `bed[:AXIS[,MARGIN]]` (a poured bed: from the lowest
    /// sphere bottom along AXIS, default z, to the free surface less MARGIN, default 2d), or
    /// their intersection joined by `&` (quote it) when that is a box or a cylinder, e.g.
    /// `'cylinder:z,0.5,0.5,0.4,0,1&inset:2d'`. Lengths in file units or `…d`.
    #[arg(long, value_name = "REGION", allow_hyphen_values = true)]
    region: Option<Region>,
    /// Radical (Laguerre) Voronoi cells: per-particle volume, local φ, faces, area, wall and
    /// surface flags; φ_Voronoi, local φ mean and spread per frame, and the k-Gamma shape for
    /// a frame of one size (per size class with --size-classes).
    #[arg(long)]
    voronoi: bool,
    /// With --voronoi, in a box with a non-periodic axis or in a region: an unclipped cell
    /// reaching farther than LEN from its particle is open at a free surface (`surface_cell`),
    /// left out of φ_Voronoi and the local-φ statistics (dense packings' cells reach about 1.1 d).
    #[arg(
        long,
        value_name = "LEN",
        default_value = "1.2d",
        allow_hyphen_values = true
    )]
    surface_reach: Length,
    /// Remove rattlers recursively (particles with fewer than ZMIN contacts, default 4 = d + 1
    /// for frictionless spheres) and report the non-rattler Z.
    #[arg(
        long,
        value_name = "ZMIN",
        num_args = 0..=1,
        default_missing_value = "4",
        value_parser = contact_count
    )]
    rattlers: Option<u32>,
    /// The contact fabric: the tensors of LAMMPS `compute fabric` (`contact`, `branch`) over
    /// the contacts between particles, φ's principal values and axes, and scalar anisotropies.
    #[arg(long)]
    fabric: bool,
    /// A wall the packing touches, repeatable: `z=0` (a plane across z at 0), `z=lo`/`z=hi`
    /// (the box's faces), `cylinder:AXIS,C1,C2,R`. A particle within r(1 + TOL) of it touches
    /// it: Z reports wall contacts apart (`wall_contacts`, `z_wall_mean`), and the rattler
    /// removal counts them.
    #[arg(long = "walls", visible_alias = "wall", value_name = "WALL")]
    walls: Vec<granpack::analysis::walls::Wall>,
    /// The packing in slices across an axis, `AXIS:WIDTH` (e.g. `z:0.25d`), or in shells about
    /// a line, `radial:AXIS,C1,C2,WIDTH`: per bin the exact solid fraction, number density,
    /// mean Z and q6 (and local φ with `--voronoi`), in the summary's `profile` and profile.csv.
    #[arg(long, value_name = "AXIS:WIDTH|radial:AXIS,C1,C2,WIDTH")]
    profile: Option<String>,
    /// The part `--profile` covers, `LO,HI` (file units or `…d`): along the axis (default the
    /// box), or distances from the line (default out to the nearest face across).
    #[arg(
        long,
        value_name = "LO,HI",
        requires = "profile",
        allow_hyphen_values = true
    )]
    profile_range: Option<String>,
    /// Also g(ξ), ξ = |r_ij|/(r_i + r_j) (contact at ξ = 1 for any two sizes), with its own
    /// peak, minimum and CN: `auto` for frames whose radii span more than 1.05:1 (their
    /// summary then leads with g(ξ)), `xi` for every frame, `r` never.
    #[arg(long, value_name = "auto|r|xi", default_value = "auto")]
    rdf_variable: RdfVariable,
    /// Upper end of the g(ξ) range.
    #[arg(
        long,
        value_name = "XI",
        default_value_t = 2.5,
        allow_negative_numbers = true
    )]
    xi_max: f64,
    /// g(ξ) bin width in ξ.
    #[arg(
        long,
        value_name = "DXI",
        default_value_t = 0.01,
        allow_negative_numbers = true
    )]
    dxi: f64,
    /// Size classes for partial g(ξ), Z and CN per class pair and Z, local φ per class:
    /// `auto` (each distinct radius when there are at most 6, else the radius quartiles) or
    /// radius edges in file units, e.g. `0.4,0.6`. Implies g(ξ).
    #[arg(long, value_name = "auto|EDGES")]
    size_classes: Option<SizeClasses>,
}

/// A positive, finite factor.
fn positive_factor(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .ok()
        .filter(|f| *f > 0.0 && f.is_finite())
        .ok_or_else(|| format!("'{s}' is not a positive factor, e.g. 1.0008"))
}

/// `--rattlers`' optional value: a count of contacts. Its value is optional, so a file named
/// after the flag is taken for it; the message says how to write both.
fn contact_count(s: &str) -> Result<u32, String> {
    s.parse().map_err(|_| {
        format!("'{s}' is not a number of contacts: --rattlers takes an optional whole number ZMIN (default 4); to give files after it, write --rattlers=4 or put the files first")
    })
}

impl AnalysisOptions {
    /// The settings these flags ask for, or the reason they are invalid.
    pub fn settings(&self) -> Result<AnalysisSettings> {
        let xi = self.rdf_variable.xi_frames(XiSettings {
            xi_max: self.xi_max,
            dxi: self.dxi,
            classes: self.size_classes.clone(),
        });
        let settings = AnalysisSettings {
            rdf: RdfSettings {
                r_max: self.rmax,
                bins: self.bins.map(Bins::Count).unwrap_or(Bins::Width(self.dr)),
                centres: self
                    .centres
                    .or(self
                        .fast
                        .map(granpack::analysis::rdf::SampleSize::ErrorBelow))
                    .map(|size| granpack::analysis::rdf::CentreSample {
                        size,
                        seed: self.centres_seed,
                    }),
                precision: self.sweep_precision,
                edge: self.edge,
            },
            contacts: ContactSettings {
                tolerance: self.contact_tolerance,
            },
            steinhardt: SteinhardtSettings {
                ls: self.ls.clone(),
                wigner: self.w,
                rule: self.neighbours,
            },
            region: self.region.clone(),
            voronoi: self.voronoi,
            surface_reach: self.surface_reach,
            rattlers: self.rattlers,
            fabric: self.fabric,
            contact_forces: false,
            walls: self.walls.clone(),
            profile: self
                .profile
                .as_deref()
                .map(|p| {
                    granpack::analysis::profile::ProfileSettings::parse(
                        p,
                        self.profile_range.as_deref(),
                    )
                })
                .transpose()
                .map_err(anyhow::Error::msg)?,
            xi,
        };
        settings
            .validate()
            .map_err(|e| anyhow::anyhow!("{}: {e}", e.setting()))?;
        Ok(settings)
    }
}

#[derive(Args, Debug)]
pub struct AnalyseArgs {
    /// Dump files (LAMMPS/LIGGGHTS `dump custom` or `dump atom`, plain or .gz), read in order.
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// Write summary.json, metrics.csv, rdf.csv and particles.csv into DIR.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the summary as JSON on stdout instead of text.
    #[arg(long)]
    json: bool,
    /// Frames to analyse, counted from 0 over all files: Python slice `start:stop:step`
    /// (e.g. `0:-1:10`; negative counts from the end) or a list `0,4,9`. Default: all.
    #[arg(
        long,
        value_name = "SEL",
        default_value = "::1",
        allow_hyphen_values = true
    )]
    frames: FrameSelection,
    #[command(flatten)]
    analysis: AnalysisOptions,
    /// Radius (file units) for dumps that have no radius/diameter column (e.g. `dump atom`).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    radius: Option<f64>,
    /// A particle whose centre lies beyond a wall (a non-periodic face): `refuse` the frame,
    /// naming its line, or `drop` such particles with a count on stderr.
    #[arg(long, value_name = "refuse|drop", default_value = "refuse")]
    outside: granpack::io::dump::Outside,
    /// Multiply every radius by F as it is read (any format): for files whose stored sizes are
    /// not the touching ones (granpack says so for a packing.nfo that disagrees).
    #[arg(long, value_name = "F", value_parser = positive_factor)]
    diameter_scale: Option<f64>,
    /// The box of formats that store none (VTK, .xyzd): `L` (periodic cube from 0) or
    /// `XLO,XHI,YLO,YHI,ZLO,ZHI`, optionally followed by boundary flags, e.g.
    /// `0,20,0,20,0,50,pp,pp,ff` (file units). Dumps keep their own box.
    #[arg(long = "box", value_name = "BOX", allow_hyphen_values = true)]
    simbox: Option<granpack::io::BoxSpec>,
    /// Add the analysed (wrapped) centres x, y, z to particles.csv.
    #[arg(long)]
    positions: bool,
    /// Print the wall time of each stage (read, neighbours, g(r), contacts, bonds, Steinhardt, output) on stderr.
    #[arg(long)]
    timings: bool,
    /// No progress bar and no per-frame text.
    #[arg(long, short)]
    quiet: bool,
    /// Contact files (LAMMPS `dump local`, plain or compressed) whose frames pair with the atom
    /// frames by timestep: the load the contacts carry (Love–Weber stress, p, q/p, P(f/⟨f⟩),
    /// the strong network) and their fabric with LAMMPS `compute fabric`'s force tensors. Give
    /// the atom files first.
    #[arg(long, value_name = "FILE", num_args = 1..)]
    contacts: Vec<PathBuf>,
    /// Which columns of the contact files hold what, where they are not named after it:
    /// `KEY=COLUMN,…`, keys id1, id2 (required), fx fy fz (the force on id1) or fnx fny fnz with
    /// ftx fty ftz (its normal and tangential parts), dist. For LAMMPS' gran styles, whose
    /// pair/local `fx fy fz` are the normal part and p1–p3 the tangential:
    /// `id1=c_pi[1],id2=c_pi[2],fnx=c_pf[2],fny=c_pf[3],fnz=c_pf[4],ftx=c_pf[5],fty=c_pf[6],ftz=c_pf[7]`.
    #[arg(long, value_name = "KEY=COLUMN,…", requires = "contacts")]
    contact_columns: Option<granpack::io::contacts::ContactColumnMap>,
    /// Analyse only part K of N (K from 0) of the selected frames, a contiguous block, for
    /// spreading one analysis over machines; needs --out, and `granpack merge` joins the parts
    /// into what one run writes.
    #[arg(long, value_name = "K/N")]
    shard: Option<granpack::io::Shard>,
}

/// Exit status of a run stopped by Ctrl-C (128 + SIGINT, as a shell reports it).
pub const INTERRUPTED: u8 = 130;

pub fn run(a: AnalyseArgs) -> Result<ExitCode> {
    let mut settings = a.analysis.settings()?;
    settings.contact_forces = !a.contacts.is_empty();
    super::STOPPABLE.store(true, std::sync::atomic::Ordering::Relaxed);
    if let Some(r) = a.radius {
        if !(r > 0.0 && r.is_finite()) {
            anyhow::bail!("--radius must be positive");
        }
    }
    if a.shard.is_some() && a.out.is_none() {
        anyhow::bail!(
            "--shard needs --out DIR: each part writes its own folder for `granpack merge`"
        );
    }
    // A part's block of the selection: the selection is resolved over every frame of the files
    // (which takes one quick pass over them), then cut into N contiguous blocks.
    let part = match a.shard {
        None => None,
        Some(shard) => {
            let mut total = 0;
            for f in &a.files {
                total += granpack::io::dump::count_frames(f)?;
            }
            let selected = a.frames.indices(total);
            Some((shard, selected.len(), shard.block(&selected).to_vec()))
        }
    };
    let options = BatchOptions {
        settings,
        frames: match &part {
            None => a.frames.clone(),
            Some((_, _, block)) => FrameSelection::List(block.iter().map(|&i| i as i64).collect()),
        },
        read: ReadOptions {
            radius_override: a.radius,
            simbox: a.simbox.as_ref().map(|b| b.0.clone()),
            outside: a.outside,
            diameter_scale: a.diameter_scale,
        },
        contacts: a.contacts.clone(),
        contact_columns: a.contact_columns.clone().unwrap_or_default(),
    };
    let mut rdf_file = None;
    let mut particles_file = None;
    let mut xi_file: Option<AtomicFile> = None;
    let mut profile_file: Option<AtomicFile> = None;
    let mut forces_file: Option<AtomicFile> = None;
    let mut orientation_file: Option<AtomicFile> = None;
    // Held to the end: the folder is this run's while it writes.
    let mut _out_lock = None;
    if let Some(dir) = &a.out {
        _out_lock = Some(granpack::io::atomic::prepare_output_dir(dir)?);
        let mut r = AtomicFile::create(dir.join("rdf.csv"))?;
        writeln!(r, "{RDF_CSV_HEADER}")?;
        let mut p = AtomicFile::create(dir.join("particles.csv"))?;
        writeln!(
            p,
            "{}",
            particles_header(&Layout::of(&options.settings), a.analysis.w, a.positions)
        )?;
        rdf_file = Some(r);
        particles_file = Some(p);
        if options.settings.profile.is_some() {
            let mut p = AtomicFile::create(dir.join("profile.csv"))?;
            writeln!(p, "{}", granpack::results::PROFILE_CSV_HEADER)?;
            profile_file = Some(p);
        }
        if options.settings.fabric || options.settings.contact_forces {
            let mut w = AtomicFile::create(dir.join("contact_orientation.csv"))?;
            writeln!(w, "{}", granpack::results::ORIENTATION_CSV_HEADER)?;
            orientation_file = Some(w);
        }
        if options.settings.contact_forces {
            let mut w = AtomicFile::create(dir.join("force_distribution.csv"))?;
            writeln!(w, "{}", granpack::results::FORCES_CSV_HEADER)?;
            forces_file = Some(w);
        }
    }
    let show_progress = !a.quiet && std::io::stderr().is_terminal();
    let bar = ProgressBar::hidden();
    let mut records = Vec::new();
    let mut text = String::new();
    let mut warned = std::collections::BTreeSet::new();
    let mut frame_rdfs = Vec::new();
    let result = analyse_files(
        &a.files,
        &options,
        &mut |total| {
            if show_progress {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                match total {
                    Some(t) => {
                        bar.set_length(t as u64);
                        bar.set_style(
                            ProgressStyle::with_template(
                                "{bar:40} {pos}/{len} frames {elapsed} (eta {eta})",
                            )
                            .unwrap(),
                        );
                    }
                    None => bar.set_style(
                        ProgressStyle::with_template("{spinner} {pos} frames {elapsed} {per_sec}")
                            .unwrap(),
                    ),
                }
            }
        },
        &mut |f| {
            bar.inc(1);
            let t_write = std::time::Instant::now();
            if let Some(w) = rdf_file.as_mut() {
                write_rdf_rows(w, &f.index.to_string(), &f.analysis.rdf)?;
            }
            if let Some(w) = particles_file.as_mut() {
                write_particle_rows(w, f.index, f.analysis, a.positions)?;
            }
            if let (Some(dir), Some(x)) = (&a.out, f.analysis.xi.as_ref()) {
                // Opened at the first frame with g(ξ): by default only frames of several
                // sizes have one.
                if xi_file.is_none() {
                    let mut w = AtomicFile::create(dir.join("rdf_xi.csv"))?;
                    writeln!(w, "{XI_CSV_HEADER}")?;
                    xi_file = Some(w);
                }
                if let Some(w) = xi_file.as_mut() {
                    write_xi_rows(w, &f.index.to_string(), x)?;
                }
            }
            if let (Some(w), Some(p)) = (profile_file.as_mut(), f.analysis.profile.as_ref()) {
                granpack::results::write_profile_rows(w, &f.index.to_string(), p)?;
            }
            if let (Some(w), Some(fabric)) = (orientation_file.as_mut(), f.analysis.fabric.as_ref())
            {
                granpack::results::write_orientation_rows(w, &f.index.to_string(), fabric)?;
            }
            if let (Some(w), Some(l)) = (forces_file.as_mut(), f.analysis.load.as_ref()) {
                let d = &l.force_distribution;
                granpack::results::write_force_rows(w, &f.index.to_string(), d)?;
            }
            records.push(frame_json(f.index, f.analysis));
            if part.is_some() {
                frame_rdfs.push(f.analysis.rdf.clone());
            }
            text += &frame_text(f.index, f.analysis);
            let info = &f.analysis.info;
            if let (Some(c), false) = (&f.analysis.fast, a.quiet) {
                let predicted: Vec<String> = c
                    .predicted
                    .iter()
                    .map(|(k, v)| format!("{k} {:.2} %", 100.0 * v))
                    .collect();
                bar.suspend(|| {
                    say!(
                        "--fast {}: {} frame {}: chose --centres {:.4} (limited by {}; predicted relative errors: {})",
                        c.threshold,
                        info.file,
                        info.frame_in_file,
                        c.fraction,
                        c.limiting,
                        if predicted.is_empty() { "0".to_string() } else { predicted.join(", ") }
                    )
                });
            }
            for w in &f.analysis.warnings {
                // Once per message: a long dump of one bed would repeat it every frame.
                if warned.insert(w.clone()) {
                    bar.suspend(|| {
                        say!("warning: {} frame {}: {w}", info.file, info.frame_in_file)
                    });
                }
            }
            if info.coincident_pairs > 0 {
                bar.suspend(|| {
                    say!(
                        "warning: {} frame {}: {} pairs of particles at distance 0 (their bonds are left out of the bond order)",
                        info.file, info.frame_in_file, info.coincident_pairs
                    )
                });
            }
            if a.timings {
                let t = &f.analysis.times;
                say!(
                    "timings frame {}: read {:.3} s, neighbours {:.3} s, g(r) {:.3} s, contacts {:.3} s, bond list {:.3} s, steinhardt {:.3} s, voronoi {:.3} s, gather {:.3} s, contact file {:.3} s, load {:.3} s, write {:.3} s",
                    f.index, f.read_seconds, t.neighbours, t.rdf, t.contacts, t.bond_list, t.steinhardt, t.voronoi, t.gather,
                    t.contact_read, t.load, t_write.elapsed().as_secs_f64()
                );
            }
            Ok(())
        },
    );
    bar.finish_and_clear();
    for w in &result.warnings {
        say!("warning: {w}");
    }
    let combined = result.combined_rdf.as_ref();
    // Each metric's mean and standard error over the frames, from the table metrics.csv holds.
    let table = metrics_csv(&records, &Layout::of(&options.settings).covering(&records));
    let summary = Summary {
        combined_rdf: combined.map(rdf_json),
        complete: result.error.is_none(),
        error: result.error.as_ref().map(|e| e.to_string()),
        files: a.files.iter().map(|p| p.display().to_string()).collect(),
        frame_statistics: granpack::results::frame_stats::frame_statistics(&table),
        frames: records,
        granpack: env!("CARGO_PKG_VERSION").into(),
        settings: SummarySettings::of(&options.settings, a.frames.to_string()),
    };
    if let Some(dir) = &a.out {
        let mut r = rdf_file.take().unwrap();
        if let Some(c) = combined.filter(|c| c.frames > 1) {
            write_rdf_rows(&mut r, "all", c)?;
        }
        r.commit()?;
        particles_file.take().unwrap().commit()?;
        if let Some(x) = xi_file.take() {
            x.commit()?;
        }
        if let Some(p) = profile_file.take() {
            p.commit()?;
            // A part's chart would show its frames alone: the merge has the profile.csv.
            if part.is_none() {
                let source = a.files[0].file_name().unwrap_or_default().to_string_lossy();
                let title = format!("solid fraction profile, {source}");
                let chart = granpack::plot::profile_chart(&dir.join("profile.csv"), &title)?;
                granpack::plot::render(&chart, dir)?;
            }
        }
        if let Some(w) = orientation_file.take() {
            w.commit()?;
            let csv = dir.join("contact_orientation.csv");
            // A part's rose would show its frames alone; one without contacts has no rose.
            if part.is_none() {
                let source = a.files[0].file_name().unwrap_or_default().to_string_lossy();
                let title = format!("contact normals, {source}");
                if let Some(rose) = granpack::plot::rose_chart(&csv, &title)? {
                    granpack::plot::render_rose(&rose, dir)?;
                }
            }
        }
        if let Some(w) = forces_file.take() {
            w.commit()?;
            if part.is_none() {
                let source = a.files[0].file_name().unwrap_or_default().to_string_lossy();
                let title = format!("contact force distribution, {source}");
                let csv = dir.join("force_distribution.csv");
                let chart = granpack::plot::force_distribution_chart(&csv, &title)?;
                granpack::plot::render(&chart, dir)?;
            }
        }
        let mut m = AtomicFile::create(dir.join("metrics.csv"))?;
        m.write_all(table.as_bytes())?;
        m.commit()?;
        let mut s = AtomicFile::create(dir.join("summary.json"))?;
        s.write_all(spelled(serde_json::to_string_pretty(&summary)?).as_bytes())?;
        s.commit()?;
        // Last, so that a folder with a state file holds a whole part.
        if let Some((shard, selected, block)) = &part {
            let state = ShardState {
                granpack: env!("CARGO_PKG_VERSION").into(),
                index: shard.index,
                count: shard.count,
                selected: *selected,
                frames: block.clone(),
                rdf: std::mem::take(&mut frame_rdfs),
            };
            let mut s = AtomicFile::create(dir.join(SHARD_FILE))?;
            serde_json::to_writer(&mut s, &state)?;
            s.commit()?;
        }
    }
    if a.json {
        super::print_stdout(&(serde_json::to_string_pretty(&summary)? + "\n"))?;
    } else if !a.quiet {
        super::print_stdout(&text)?;
        if let Some(c) = combined.filter(|c| c.frames > 1) {
            super::print_stdout(&combined_text(c))?;
        }
    }
    match result.error {
        None => {
            if let Some((shard, selected, _)) = part.as_ref().filter(|p| p.2.is_empty()) {
                say!(
                    "note: part {shard} of {selected} selected frames holds none; its folder is empty of frames and merges as such"
                );
                return Ok(ExitCode::SUCCESS);
            }
            if result.frames_analysed == 0 {
                if result.empty_frames > 0 {
                    say!(
                        "error: no frame with atoms: the {} frame(s) selected by --frames {} all have NUMBER OF ATOMS 0",
                        result.empty_frames, a.frames
                    );
                    return Ok(ExitCode::from(1));
                }
                say!("error: no frame selected by --frames {}", a.frames);
                return Ok(ExitCode::from(1));
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(granpack::analysis::batch::BatchError::Cancelled { .. }) => {
            say!(
                "interrupted: {} frame(s) analysed{}",
                result.frames_analysed,
                if a.out.is_some() {
                    " and their results written"
                } else {
                    ""
                }
            );
            Ok(ExitCode::from(INTERRUPTED))
        }
        Some(e) => {
            say!("error: {e}");
            if result.frames_analysed > 0 {
                say!(
                    "note: the {} frame(s) before it were analysed{}",
                    result.frames_analysed,
                    if a.out.is_some() {
                        " and their results written"
                    } else {
                        ""
                    }
                );
            }
            Ok(ExitCode::from(1))
        }
    }
}
