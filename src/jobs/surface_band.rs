//! The band between two shapes without axial symmetry (a scene with
//! `discretization.n_u`, issue 40): both ends relaxed and certified as by the
//! 2-D `relax` ([`crate::jobs::surface`]), the band (started along the turn
//! between turned twins, [`crate::jobs::turns`]) run by the same engine as
//! the axisymmetric one in the surface's u-averaged L² metric, split at every
//! intermediate minimum it meets ([`crate::jobs::chain`]), each saddle refined
//! on the exact 2-D Hessian and its order counted by that Hessian's inertia;
//! then every image of the path re-evaluated on the finer rule.

use crate::error::{Error, Result};
use crate::jobs::chain::{self, Chain, Segments};
use crate::jobs::surface::{self, SurfaceGuess, SurfaceRelaxed};
use crate::jobs::transition::{self, Endpoint, Transition};
use crate::jobs::turns;
use crate::model::surface::{RuleCheck, SurfaceModel};
use crate::numerics::metric::{same_point, BandedMetric, Metric};
use crate::numerics::neb::precondition::Preconditioning;
use crate::numerics::neb::{self, BandObserver};
use crate::scene::{BandPreconditioner, MetricKind, Scene};
use rayon::prelude::*;

/// A chain's model for a 2-D scene (see [`Segments`]).
pub struct Surface<'a> {
    scene: &'a Scene,
    surface: &'a SurfaceModel,
    metric: BandedMetric,
}

impl<'a> Surface<'a> {
    /// The 2-D model `surface` of `scene`; refused where the scene asks for a
    /// band metric the surface model does not have (`neb.metric`).
    pub fn new(scene: &'a Scene, surface: &'a SurfaceModel) -> Result<Self> {
        if scene.neb.metric != MetricKind::L2 {
            return Err(Error::Scene {
                file: scene.name.clone(),
                key: "neb.metric".into(),
                reason: "a band of shapes without axial symmetry runs in the u-averaged L² metric only: set neb.metric = \"l2\"".into(),
            });
        }
        Ok(Surface {
            scene,
            surface,
            metric: surface.metric()?,
        })
    }
}

impl Surface<'_> {
    /// The band of `movable` images a band from `a` to `b` starts from: `a`
    /// turned step by step where `b` is its turned copy
    /// ([`turns::turn_path`], the shorter way round; the straight band
    /// would pass their mean), the straight band otherwise. Refused where
    /// the two are turned copies and every turn is a symmetry (the
    /// actuation does not depend on `u`): they are one minimum of the
    /// continuum, and a barrier between them would be the mesh's.
    fn start(&self, a: &Endpoint, b: &Endpoint, movable: usize) -> Result<Vec<Vec<f64>>> {
        let (xa, xb) = (&a.relaxation.x, &b.relaxation.x);
        let turn = turns::best_turn(self.surface, &self.metric, xb, xa).filter(|t| t.copies());
        let Some(turn) = turn else {
            return Ok(neb::interpolate(xa, xb, movable));
        };
        if !self.scene.actuation_depends_on_u() {
            return Err(Error::Refused(format!(
                "the endpoints `{}` and `{}` are turned copies of one minimum (to {:.1e} of its non-axisymmetric part) and every turn about the axis is a symmetry of the scene: there is no transition between them",
                a.origin, b.origin, turn.distance
            )));
        }
        let circumference = self.surface.n_u() as f64 * self.surface.landscape.u.knots.spacing();
        let by = turn.by.rem_euclid(circumference);
        let by = if by > 0.5 * circumference {
            by - circumference
        } else {
            by
        };
        turns::turn_path(self.surface, (xa, xb), by, movable)
    }
}

impl Segments for Surface<'_> {
    fn metric(&self) -> &dyn Metric {
        &self.metric
    }

    /// The band from `a` to `b`: from `initial` (its ends replaced by `a` and
    /// `b`), or from [`Surface::start`], grown from one movable image unless the
    /// scene says `neb.grow = false` (no perturbation: `neb.perturbation` is
    /// the axisymmetric model's); preconditioned as `neb.preconditioner` says.
    /// Where every turn about the axis is a symmetry (the actuation does not
    /// depend on `u`), its saddle's index is counted on the states orthogonal
    /// to the turn's generator there ([`turns::generator`]): a negative
    /// eigenvalue along the turn is the mesh's pinning, not an instability.
    fn band(
        &self,
        a: &Endpoint,
        b: &Endpoint,
        initial: Option<Vec<Vec<f64>>>,
        observer: &mut dyn BandObserver,
    ) -> Result<Transition> {
        let (xa, xb) = (&a.relaxation.x, &b.relaxation.x);
        if same_point(&self.metric, xa, xb) {
            return Err(Error::Refused(format!(
                "the endpoints `{}` and `{}` relax to the same minimum (E = {:.12}): there is no transition between them; name two distinct minima",
                a.origin, b.origin, a.relaxation.energy
            )));
        }
        let settings = self.scene.neb.settings;
        let grown = initial.is_none() && self.scene.neb.grow;
        let start = match initial {
            Some(mut band) => {
                let m = band.len();
                band[0] = xa.clone();
                band[m - 1] = xb.clone();
                band
            }
            None => self.start(a, b, if grown { 1 } else { self.images() })?,
        };
        let mean_hessian;
        let preconditioning = match self.scene.neb.preconditioner {
            BandPreconditioner::None => Preconditioning::None,
            BandPreconditioner::Hessian => {
                mean_hessian = transition::endpoint_hessian(self.surface, a, b)?;
                Preconditioning::Fixed(&mean_hessian)
            }
            BandPreconditioner::Local { shift, refresh } => {
                Preconditioning::Local { shift, refresh }
            }
        };
        let band = if grown {
            neb::grow::run(
                self.surface,
                &self.metric,
                preconditioning,
                start,
                self.images(),
                &settings,
                observer,
            )?
        } else {
            neb::run(
                self.surface,
                &self.metric,
                preconditioning,
                start,
                &settings,
                observer,
            )?
        };
        let turn = |x: &[f64]| turns::generator(self.surface, &self.metric, x);
        let symmetry: Option<&transition::Symmetry<'_>> =
            (!self.scene.actuation_depends_on_u()).then_some(&turn);
        transition::analysed(
            self.surface,
            &self.metric,
            band,
            settings.max_step,
            symmetry,
        )
    }

    /// The 2-D minimum relaxed from `x` and certified as `relax` certifies one
    /// (converged, no negative eigenvalue by inertia, resolved on the finer
    /// rule).
    fn minimum_at(&self, x: Vec<f64>, origin: String) -> Result<Endpoint> {
        self.surface.check_admissible(&x)?;
        let r = surface::relax_from(
            self.scene,
            self.surface.clone(),
            x,
            std::time::Instant::now(),
        )?;
        certified(origin, r)
    }

    fn images(&self) -> usize {
        self.scene.neb.images
    }
}

/// The endpoint `r` (made as `origin` says), refused unless it is a certified
/// 2-D minimum.
pub fn certified(origin: String, r: SurfaceRelaxed) -> Result<Endpoint> {
    match r.not_minimum() {
        None => Ok(Endpoint {
            origin,
            relaxation: r.relaxation,
        }),
        Some(why) => Err(Error::Refused(format!(
            "endpoint `{origin}` is not a certified minimum of the 2-D scene ({why}): a band needs two stable shapes"
        ))),
    }
}

/// The two ends of a 2-D band, relaxed from `from` and `to` at the same time
/// and certified (the first one's refusal is reported where both fail).
pub fn endpoints(
    scene: &Scene,
    from: &SurfaceGuess,
    to: &SurfaceGuess,
) -> Result<(Endpoint, Endpoint)> {
    let (a, b) = rayon::join(|| surface::relax(scene, from), || surface::relax(scene, to));
    Ok((
        certified(from.to_string(), a?)?,
        certified(to.to_string(), b?)?,
    ))
}

/// A 2-D transition path: the chain of bands and every image of its joined
/// band re-evaluated on the finer rule (in the order of the images).
#[derive(Clone)]
pub struct SurfacePath {
    pub chain: Chain,
    pub rules: Vec<RuleCheck>,
}

impl SurfacePath {
    /// The finer rule's check of the highest saddle's image.
    pub fn saddle_rule(&self) -> &RuleCheck {
        &self.rules[self.chain.whole.saddle.image]
    }

    /// Whether every image agrees with the finer rule to
    /// [`surface::RULE_TOLERANCE`] in energy ([`RuleCheck::resolved`]).
    pub fn resolved(&self) -> bool {
        self.rules
            .iter()
            .all(|r| r.resolved(surface::RULE_TOLERANCE))
    }

    /// The first image the mesh around the cell does not resolve (turned
    /// half a knot spacing its energy changes by more than
    /// [`surface::RULE_TOLERANCE`]) and why.
    pub fn turn_warning(&self) -> Option<String> {
        self.rules.iter().enumerate().find_map(|(i, r)| {
            r.turn_warning(surface::RULE_TOLERANCE)
                .map(|why| format!("image {i} of the path is {why}"))
        })
    }
}

/// Where a 2-D band starts: the straight band, a stored one (its ends
/// replaced by the endpoints), or the lowest path through a network of
/// minima of the same scene ([`crate::jobs::lowest::path_on`]).
pub enum Start<'a> {
    Straight,
    Band(Vec<Vec<f64>>),
    Network(&'a crate::jobs::lowest::Graph),
}

/// The path from `a` to `b` on `surface` (the model of `scene`) from
/// `start`, split at its intermediate minima, each band followed by
/// `observer`; every image of the result then re-evaluated on the finer
/// rule and turned (in parallel).
pub fn run(
    scene: &Scene,
    surface: &SurfaceModel,
    (a, b): (&Endpoint, &Endpoint),
    start: Start,
    observer: &mut dyn BandObserver,
) -> Result<SurfacePath> {
    let segments = Surface::new(scene, surface)?;
    let chain = match start {
        Start::Straight => chain::run_on(&segments, a, b, None, observer)?,
        Start::Band(band) => chain::run_on(&segments, a, b, Some(band), observer)?,
        Start::Network(graph) => crate::jobs::lowest::path_on(&segments, (a, b), graph, observer)?,
    };
    let rules = chain
        .whole
        .band
        .images
        .par_iter()
        .map(|x| surface.rule_check(x, scene))
        .collect::<Result<Vec<_>>>()?;
    Ok(SurfacePath { chain, rules })
}
