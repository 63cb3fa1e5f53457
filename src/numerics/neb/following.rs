//! The force-following band's [`Step`]: the NEB forces (improved tangent,
//! springs along the tangent, climbing image) of every movable image, turned
//! into step directions by a preconditioner ([`super::precondition`]) and into
//! the band's displacement by a band optimizer ([`super::optimizer`]: FIRE or
//! L-BFGS); a step that leaves the landscape's domain is halved until it does
//! not. The directions follow the preconditioner; the forces `F` decide
//! convergence. It has no stall test ([`stop::decide`] without a window:
//! L-BFGS on Müller–Brown plateaus for long, then converges).

use super::band::{NebError, NebSettings, Result};
use super::checkpoint::{self, Memory};
use super::forces::{image_force_into, tangent_at_into, ImageForce};
use super::optimizer::{BandOptimizer, BandSpace};
use super::polyline::{distances_into, spacing_ratio};
use super::precondition::{preconditioner, Preconditioner, Preconditioning};
use super::skeleton::{evaluate_into, Assessment, Ending, Step};
#[cfg(doc)]
use super::stop;
use crate::numerics::banded::SymBanded;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;

/// The NEB forces on the movable images of a force-following band: each image's
/// force with its unit tangent, `−∇E·τ` and `‖F⊥‖` per image (zero at the
/// endpoints), the largest perpendicular force of the images that do not climb and
/// the climbing image's force (zero if none climbs).
#[derive(Default)]
struct SpringForces {
    parts: Vec<(ImageForce, Vec<f64>)>,
    tangential: Vec<f64>,
    perpendicular: Vec<f64>,
    max_perp: f64,
    climb_force: f64,
    /// work vectors: a metric gradient and a difference
    raised: Vec<f64>,
    minus: Vec<f64>,
}

impl SpringForces {
    /// The forces of `images` with `energies` and the movable images'
    /// energies and gradients `evals`, springs `spring`, `climber` climbing, in
    /// place (no allocation after the first for a band of one shape).
    fn update(
        &mut self,
        metric: &dyn Metric,
        (images, energies): (&[Vec<f64>], &[f64]),
        evals: &[(f64, Vec<f64>)],
        spring: f64,
        climber: Option<usize>,
    ) {
        let (m, dim) = (images.len(), images[0].len());
        self.parts.resize_with(m - 2, || {
            let force = ImageForce {
                force: vec![0.0; dim],
                perpendicular: 0.0,
                tangential: 0.0,
                spring: 0.0,
                climbing: false,
            };
            (force, vec![0.0; dim])
        });
        for v in [&mut self.tangential, &mut self.perpendicular] {
            v.clear();
            v.resize(m, 0.0);
        }
        for v in [&mut self.raised, &mut self.minus] {
            v.resize(dim, 0.0);
        }
        (self.max_perp, self.climb_force) = (0.0, 0.0);
        for i in 1..m - 1 {
            let (f, tau) = &mut self.parts[i - 1];
            tangent_at_into(metric, images, energies, i, tau, &mut self.minus);
            let grad = &evals[i - 1].1;
            metric.raise_into(grad, &mut self.raised);
            image_force_into(
                metric,
                [&images[i - 1], &images[i], &images[i + 1]],
                (tau, grad, &self.raised),
                (spring, climber == Some(i)),
                f,
                &mut self.minus,
            );
            if climber == Some(i) {
                self.climb_force = metric.norm(&f.force);
            } else {
                self.max_perp = self.max_perp.max(f.perpendicular);
            }
            self.tangential[i] = f.tangential;
            self.perpendicular[i] = f.perpendicular;
        }
    }
}

/// The band `images` moved by `dr` (the movable images' steps, concatenated) into
/// `trial` and evaluated there into `trial_evals`; a step that leaves the
/// landscape's domain is halved until it does not (an error once it is below
/// `1e-12 × max_step`). Returns whether the step was shortened.
fn take_step<L: Landscape + ?Sized>(
    landscape: &L,
    space: &BandSpace,
    (images, dr, max_step): (&[Vec<f64>], &mut [f64], f64),
    trial: &mut [Vec<f64>],
    trial_evals: &mut [(f64, Vec<f64>)],
) -> Result<bool> {
    let (m, dim) = (images.len(), space.dim);
    let mut shortened = false;
    loop {
        for (i, t) in trial.iter_mut().enumerate() {
            t.clear();
            if i == 0 || i == m - 1 {
                t.extend_from_slice(&images[i]);
            } else {
                let d = &dr[(i - 1) * dim..i * dim];
                t.extend(images[i].iter().zip(d).map(|(x, y)| x + 1.0 * y));
            }
        }
        if evaluate_into(landscape, &trial[1..m - 1], trial_evals) {
            return Ok(shortened);
        }
        if dr.iter().all(|x| x.abs() < 1e-300)
            || shortened && space.max_block_norm(dr) < 1e-12 * max_step
        {
            return Err(NebError::Step(
                "the band cannot move without leaving the landscape's domain".into(),
            ));
        }
        dr.iter_mut().for_each(|x| *x *= 0.5);
        shortened = true;
    }
}

/// The landscape's exact Hessian as a preconditioner asks for it
/// ([`super::precondition::HessianFn`]): into the arrays it is given, the
/// first time (empty arrays) from the allocating form, which gives them their
/// shapes.
fn hessian_of<L: Landscape + ?Sized>(
    landscape: &L,
) -> impl Fn(&[f64], &mut Vec<f64>, &mut SymBanded) -> bool + Sync + '_ {
    let dim = landscape.dim();
    move |x: &[f64], g: &mut Vec<f64>, h: &mut SymBanded| {
        if g.len() == dim {
            return landscape.hessian_into(x, g, h).is_some();
        }
        match landscape.hessian(x) {
            Some((_, grad, hess)) => {
                (*g, *h) = (grad, hess);
                true
            }
            None => false,
        }
    }
}

/// A force-following band of `m` images on a landscape of dimension `dim`:
/// its optimizer and preconditioner, the movable images' energies and
/// gradients, its forces, and the work arrays of its iterations (made at the
/// start and in the first iteration, then reused).
pub struct Following<'a, L: ?Sized> {
    landscape: &'a L,
    metric: &'a dyn Metric,
    settings: NebSettings,
    dim: usize,
    opt: Box<dyn BandOptimizer>,
    precond: Box<dyn Preconditioner + 'a>,
    /// The image that climbed last (its change resets the optimizer).
    last_climber: Option<usize>,
    evals: Vec<(f64, Vec<f64>)>,
    forces: SpringForces,
    trial: Vec<Vec<f64>>,
    trial_evals: Vec<(f64, Vec<f64>)>,
    directions: Vec<f64>,
    dr: Vec<f64>,
    dist: Vec<f64>,
    difference: Vec<f64>,
}

impl<'a, L: Landscape + ?Sized> Following<'a, L> {
    /// The band of `m` images with the optimizer `opt` and `preconditioning`
    /// on `landscape` in `metric`.
    pub fn new(
        landscape: &'a L,
        metric: &'a dyn Metric,
        (opt, preconditioning): (Box<dyn BandOptimizer>, Preconditioning<'a>),
        settings: &NebSettings,
        m: usize,
    ) -> Self {
        let dim = landscape.dim();
        Following {
            landscape,
            metric,
            settings: *settings,
            dim,
            opt,
            precond: preconditioner(preconditioning, metric, dim),
            last_climber: None,
            evals: vec![(0.0, vec![0.0; dim]); m - 2],
            forces: SpringForces::default(),
            trial: vec![],
            trial_evals: vec![],
            directions: vec![0.0; (m - 2) * dim],
            dr: vec![0.0; (m - 2) * dim],
            dist: Vec::with_capacity(m),
            difference: Vec::with_capacity(dim),
        }
    }
}

impl<L: Landscape + ?Sized> Step for Following<'_, L> {
    const STALL_WINDOW: Option<usize> = None;

    fn memory(&self) -> Memory {
        let mut memory = self.opt.memory();
        let anchor = self.precond.anchor();
        memory.extend([
            (
                "last_climber".into(),
                self.last_climber.map(|c| c as f64).into_iter().collect(),
            ),
            (
                "anchor_iteration".into(),
                anchor.map(|(i, _)| i as f64).into_iter().collect(),
            ),
            (
                "anchor_images".into(),
                anchor.map_or(vec![], |(_, x)| x.concat()),
            ),
        ]);
        memory
    }

    fn restore(&mut self, memory: &Memory) -> Result<()> {
        let dim = self.dim;
        self.opt.restore(memory, self.evals.len() * dim)?;
        self.last_climber = checkpoint::optional(memory, "last_climber")?
            .map(|c| checkpoint::as_count(c, "last_climber"))
            .transpose()?;
        let anchor = checkpoint::rows(memory, "anchor_images", dim)?;
        if let Some(at) = checkpoint::optional(memory, "anchor_iteration")? {
            self.precond.prepare(
                &hessian_of(self.landscape),
                &anchor,
                checkpoint::as_count(at, "anchor_iteration")?,
            )?;
        }
        Ok(())
    }

    fn evaluate(&mut self, images: &[Vec<f64>]) -> bool {
        let m = images.len();
        let inside = evaluate_into(self.landscape, &images[1..m - 1], &mut self.evals);
        (self.trial, self.trial_evals) = (images.to_vec(), self.evals.clone());
        inside
    }

    fn warm(&self, images: &[Vec<f64>]) {
        let (landscape, dim) = (self.landscape, self.dim);
        rayon::broadcast(|_| {
            let mut g = vec![0.0; dim];
            let _ = landscape.gradient_into(&images[1], &mut g);
        });
    }

    fn energies(&self, out: &mut [f64]) {
        for (e, (energy, _)) in out.iter_mut().zip(&self.evals) {
            *e = *energy;
        }
    }

    fn rearrange(&mut self, _: &mut Vec<Vec<f64>>, _: Option<usize>) -> Result<bool> {
        Ok(false)
    }

    fn forces(
        &mut self,
        images: &[Vec<f64>],
        energies: &[f64],
        climber: Option<usize>,
    ) -> Assessment {
        let (f, s) = (&mut self.forces, &self.settings);
        f.update(
            self.metric,
            (images, energies),
            &self.evals,
            s.spring,
            climber,
        );
        // The forces change character when another image starts to climb.
        if climber.is_some() && self.last_climber != climber {
            self.opt.reset();
            self.last_climber = climber;
        }
        distances_into(self.metric, images, &mut self.dist, &mut self.difference);
        Assessment {
            max_perp: f.max_perp,
            climb_force: f.climb_force,
            converged: f.max_perp <= s.force_tol
                && (!s.climb || (climber.is_some() && f.climb_force <= s.force_tol)),
            spacing: spacing_ratio(&self.dist),
        }
    }

    fn climbing_on(&mut self) {
        self.opt.reset();
    }

    fn step(
        &mut self,
        images: &mut Vec<Vec<f64>>,
        _: Option<usize>,
        iteration: usize,
    ) -> Result<()> {
        let (m, dim) = (images.len(), self.dim);
        self.precond
            .prepare(&hessian_of(self.landscape), &images[1..m - 1], iteration)?;
        for ((i, (f, tau)), out) in self
            .forces
            .parts
            .iter()
            .enumerate()
            .zip(self.directions.chunks_mut(dim))
        {
            self.precond
                .direction(i, (f, tau, &self.evals[i].1), self.settings.spring, out);
        }
        let space = BandSpace {
            metric: self.metric,
            geometry: self.precond.as_ref(),
            dim,
        };
        self.opt.step(
            &space,
            &self.directions,
            self.settings.max_step,
            &mut self.dr,
        );
        let shortened = take_step(
            self.landscape,
            &space,
            (images, &mut self.dr, self.settings.max_step),
            &mut self.trial,
            &mut self.trial_evals,
        )?;
        if shortened {
            self.opt.reset();
        }
        std::mem::swap(images, &mut self.trial);
        std::mem::swap(&mut self.evals, &mut self.trial_evals);
        Ok(())
    }

    fn finish(self) -> Ending {
        Ending {
            gradients: self.evals.into_iter().map(|e| e.1).collect(),
            forces: (self.forces.tangential, self.forces.perpendicular),
        }
    }
}
