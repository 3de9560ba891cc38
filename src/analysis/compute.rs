//! The entry to a frame's analysis: the exact pipeline, or `--fast`'s choice of centres around
//! it, on the frame's reduced cell.

use super::checks::size_outlier_note;
use super::frame::FrameAnalysis;
use super::rdf::{CentreSample, SampleSize};
use super::settings::{AnalysisError, AnalysisSettings, Cancel, NoCancel};
use crate::frame::Frame;

impl FrameAnalysis {
    pub fn compute(frame: &Frame, settings: &AnalysisSettings) -> Result<FrameAnalysis, String> {
        Self::compute_cancellable(frame, settings, &NoCancel).map_err(|e| e.to_string())
    }

    /// [`FrameAnalysis::compute_cancellable`], and with a contact file's frame of the same
    /// timestep the load its contacts carry ([`super::load`]) and the fabric of those contacts
    /// (in place of the geometric one).
    pub fn compute_with_contacts(
        frame: &Frame,
        contacts: Option<&crate::io::contacts::ContactFrame>,
        settings: &AnalysisSettings,
        cancel: &dyn Cancel,
    ) -> Result<FrameAnalysis, AnalysisError> {
        let mut analysis = Self::compute_cancellable(frame, settings, cancel)?;
        let Some(contacts) = contacts else {
            return Ok(analysis);
        };
        let started = std::time::Instant::now();
        let forces = super::load::ContactForces::resolve(frame, contacts)?;
        let inside = analysis
            .particles
            .in_region
            .as_ref()
            .filter(|k| k.len() == frame.len());
        let volume = match &analysis.region {
            Some(r) => (r.volume, format!("the region {}", r.resolved)),
            None if frame.simbox.fully_periodic() => {
                (frame.simbox.volume(), "the periodic box".to_string())
            }
            None => {
                analysis.warnings.push(format!("the stress is over the volume of the box, which walls bound and a bed need not fill: give {} (e.g. bed) for the stress of the packing itself", crate::setting::Setting::Region));
                (frame.simbox.volume(), "the box".to_string())
            }
        };
        // Each particle's stress over its cell when every particle has one (`--voronoi`).
        let cells = analysis
            .particles
            .voronoi
            .as_ref()
            .map(|v| &v.volume[..])
            .filter(|v| v.len() == frame.len() && v.iter().all(|x| x.is_finite() && *x > 0.0));
        let cells = match cells {
            Some(v) => super::load::ParticleVolumes::Cells(v),
            None => super::load::ParticleVolumes::Spheres,
        };
        let (fabric, load) = super::load::summarise(
            &forces,
            (&frame.radii, cells),
            |r| inside.is_none_or(|k| k[r]),
            volume,
        );
        if analysis.particles.ids.len() == frame.len() {
            analysis.particles.load = Some(super::frame::ParticleLoad {
                sigma1: load.sigma1.clone(),
                chain: load.chains.chain_of.clone(),
            });
        }
        analysis.fabric = Some(fabric);
        analysis.load = Some(load);
        analysis.times.load = started.elapsed().as_secs_f64();
        Ok(analysis)
    }

    /// [`FrameAnalysis::compute`], asking `cancel` between stages (and within the long ones).
    pub fn compute_cancellable(
        frame: &Frame,
        settings: &AnalysisSettings,
        cancel: &dyn Cancel,
    ) -> Result<FrameAnalysis, AnalysisError> {
        // A cell sheared far (xy of many box lengths) is the same lattice as its reduced cell,
        // which needs few images.
        let reduced = frame.with_reduced_cell();
        let frame = reduced.as_ref().unwrap_or(frame);
        let analysis = match settings.rdf.centres {
            Some(CentreSample {
                size: SampleSize::ErrorBelow(t),
                seed,
            }) => super::fast::compute(frame, settings, t, seed, cancel),
            _ => super::pipeline::run(frame, settings, cancel),
        };
        let mut analysis = analysis.map_err(|e| match e {
            // A refusal in mean diameters names the particle that sets them, if one does.
            AnalysisError::Refused(m) => match size_outlier_note(frame) {
                Some(note) => AnalysisError::Refused(format!("{m}; {note}")),
                None => AnalysisError::Refused(m),
            },
            other => other,
        })?;
        if let Some(p) = &settings.profile {
            let t = &analysis.particles;
            let of = super::profile::Particles {
                positions: &t.positions,
                radii: &t.radii,
                contacts: &t.contacts,
                q6: t.orders.iter().find(|o| o.0 == 6).map(|o| o.1.as_slice()),
                local_phi: t.voronoi.as_ref().map(|v| v.local_phi.as_slice()),
            };
            let d = frame.mean_diameter();
            analysis.profile = Some(super::profile::profile(&of, &frame.simbox, d, p)?);
        }
        Ok(analysis)
    }
}
