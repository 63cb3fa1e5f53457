//! Optimizers that move a whole band along its NEB forces (Sheppard, Terrell &
//! Henkelman, J. Chem. Phys. 128, 134106, 2008): FIRE and a global limited-memory
//! quasi-Newton. Both see the band as one vector of the movable images and use the
//! band metric (the sum of the images' metric inner products).

pub use super::band::OptimizerKind;
use super::band::{NebError, Result};
use super::checkpoint::{self, Memory};
use super::precondition::Preconditioner;
use crate::numerics::metric::Metric;
use crate::numerics::vector::two_loop_in_place;
use std::collections::VecDeque;

/// The band as one vector: `images` blocks of `dim` coordinates. Steps are measured
/// in the band's `metric`; the optimizer's inner products are the preconditioner's
/// (the metric itself when there is none), image by image.
pub struct BandSpace<'a> {
    pub metric: &'a dyn Metric,
    pub geometry: &'a dyn Preconditioner,
    pub dim: usize,
}

impl BandSpace<'_> {
    /// `Σ_i ⟨a_i, b_i⟩` in the optimizer's geometry.
    pub fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        a.chunks(self.dim)
            .zip(b.chunks(self.dim))
            .enumerate()
            .map(|(i, (x, y))| self.geometry.dot(i, x, y))
            .sum()
    }

    /// The largest metric norm of one image's block (a step length).
    pub fn max_block_norm(&self, a: &[f64]) -> f64 {
        a.chunks(self.dim)
            .map(|x| self.metric.norm(x))
            .fold(0.0, f64::max)
    }

    /// Scales `a` so that no image moves farther than `max_step`.
    pub fn cap(&self, a: &mut [f64], max_step: f64) {
        let largest = self.max_block_norm(a);
        if largest > max_step {
            let s = max_step / largest;
            a.iter_mut().for_each(|v| *v *= s);
        }
    }
}

/// A band optimizer: from the forces at the current band, the displacement to take.
/// It keeps its work arrays: a step after the first on a band of one length
/// allocates nothing.
pub trait BandOptimizer {
    /// The displacement for forces `force` into `dr` (of the same length; no
    /// image moves farther than `max_step`).
    fn step(&mut self, space: &BandSpace, force: &[f64], max_step: f64, dr: &mut [f64]);

    /// Forgets the history (after a step had to be shortened or the forces changed
    /// character, e.g. when the climbing image switches on).
    fn reset(&mut self);

    /// Its memory, to continue exactly from it ([`BandOptimizer::restore`]).
    fn memory(&self) -> Memory;

    /// Takes up the `memory` of an optimizer of its kind on a band of `len`
    /// coordinates; refused where it does not fit.
    fn restore(&mut self, memory: &Memory, len: usize) -> Result<()>;
}

/// The force-following optimizer of `kind` with its default parameters (`None` for
/// the Newton band, whose step is [`super::newton::NewtonBand`]).
pub fn optimizer(kind: OptimizerKind) -> Option<Box<dyn BandOptimizer>> {
    match kind {
        OptimizerKind::Newton => None,
        OptimizerKind::Fire => Some(Box::new(Fire::default())),
        OptimizerKind::Lbfgs => Some(Box::new(BandLbfgs::new(20))),
    }
}

/// FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201, 2006) with unit masses and the
/// parameters of the paper: `N_min = 5`, `f_inc = 1.1`, `f_dec = 0.5`,
/// `α_start = 0.1`, `f_α = 0.99`, time step 0.1 growing to at most 1.
#[derive(Clone, Debug)]
pub struct Fire {
    /// the velocity; empty after a reset (then zero)
    v: Vec<f64>,
    dt: f64,
    alpha: f64,
    since_reset: usize,
}

const FIRE_DT_MAX: f64 = 1.0;
const FIRE_N_MIN: usize = 5;
const FIRE_F_INC: f64 = 1.1;
const FIRE_F_DEC: f64 = 0.5;
const FIRE_A_START: f64 = 0.1;
const FIRE_F_A: f64 = 0.99;

impl Default for Fire {
    fn default() -> Self {
        Fire {
            v: Vec::new(),
            dt: 0.1,
            alpha: FIRE_A_START,
            since_reset: 0,
        }
    }
}

impl BandOptimizer for Fire {
    fn step(&mut self, space: &BandSpace, force: &[f64], max_step: f64, dr: &mut [f64]) {
        let v = &mut self.v;
        if v.len() != force.len() {
            v.clear();
            v.resize(force.len(), 0.0);
        }
        let power = space.dot(v, force);
        if power > 0.0 {
            let (vn, fn_) = (space.dot(v, v).sqrt(), space.dot(force, force).sqrt());
            for (vi, fi) in v.iter_mut().zip(force) {
                *vi = (1.0 - self.alpha) * *vi + self.alpha * vn * fi / fn_;
            }
            if self.since_reset > FIRE_N_MIN {
                self.dt = (self.dt * FIRE_F_INC).min(FIRE_DT_MAX);
                self.alpha *= FIRE_F_A;
            }
            self.since_reset += 1;
        } else {
            v.iter_mut().for_each(|x| *x = 0.0);
            self.alpha = FIRE_A_START;
            self.dt *= FIRE_F_DEC;
            self.since_reset = 0;
        }
        for (vi, fi) in v.iter_mut().zip(force) {
            *vi += self.dt * fi;
        }
        dr.iter_mut()
            .zip(v.iter())
            .for_each(|(d, x)| *d = self.dt * x);
        space.cap(dr, max_step);
    }

    fn memory(&self) -> Memory {
        vec![
            ("velocity".into(), self.v.clone()),
            (
                "fire".into(),
                vec![self.dt, self.alpha, self.since_reset as f64],
            ),
        ]
    }

    fn restore(&mut self, memory: &Memory, len: usize) -> Result<()> {
        let v = checkpoint::entry(memory, "velocity", None)?;
        if !v.is_empty() && v.len() != len {
            return Err(NebError::Saved(format!(
                "the band's saved velocity has {} entries, not {len}",
                v.len()
            )));
        }
        let fire = checkpoint::entry(memory, "fire", Some(3))?;
        self.v = v.to_vec();
        (self.dt, self.alpha) = (fire[0], fire[1]);
        self.since_reset = checkpoint::as_count(fire[2], "fire")?;
        Ok(())
    }

    fn reset(&mut self) {
        self.v.clear();
        self.alpha = FIRE_A_START;
        self.since_reset = 0;
        self.dt *= FIRE_F_DEC;
    }
}

/// Global L-BFGS on the band: the forces are treated as the negative gradient, the
/// pairs `(s, y = F_old − F_new)` with `⟨s, y⟩ ≤ 0.1 ‖s‖ ‖y‖` are skipped, an uphill direction
/// resets the memory, and the first step is a steepest-descent step of `max_step`.
/// A trust radius (at most `max_step`) halves, and the memory is cleared, after a
/// step that increased the band's force norm, and grows by 1.5 after one that did not.
#[derive(Clone, Debug)]
pub struct BandLbfgs {
    memory: usize,
    pairs: VecDeque<(Vec<f64>, Vec<f64>)>,
    /// The last step and the forces it was taken at.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Trust radius: the longest step now allowed (at most `max_step`).
    radius: Option<f64>,
    /// Vectors of the band's length no pair holds, kept for their storage, and
    /// the two-loop recursion's coefficients.
    spare: Vec<Vec<f64>>,
    alphas: Vec<f64>,
}

impl BandLbfgs {
    /// An optimizer keeping `memory` pairs.
    pub fn new(memory: usize) -> Self {
        BandLbfgs {
            memory,
            pairs: VecDeque::with_capacity(memory),
            last: None,
            radius: None,
            spare: Vec::new(),
            alphas: Vec::with_capacity(memory),
        }
    }

    /// Room for a memory full of pairs of vectors of length `len`, and for the
    /// last step, its forces and a force change: made once, so that later
    /// steps allocate nothing.
    fn fit(&mut self, len: usize) {
        let held = 2 * self.pairs.len() + 2 * usize::from(self.last.is_some());
        let all = 2 * self.memory + 3;
        if held + self.spare.len() < all {
            self.spare.reserve(all);
            self.pairs
                .reserve(self.memory.saturating_sub(self.pairs.len()));
            while held + self.spare.len() < all {
                self.spare.push(Vec::with_capacity(len));
            }
        }
    }

    /// A vector of length `len` from the spare ones (its entries to be overwritten).
    fn vector(&mut self, len: usize) -> Vec<f64> {
        let mut v = self.spare.pop().unwrap_or_default();
        v.resize(len, 0.0);
        v
    }

    /// Forgets every pair, keeping their vectors.
    fn forget_pairs(&mut self) {
        for (s, y) in self.pairs.drain(..) {
            self.spare.extend([s, y]);
        }
    }
}

impl BandOptimizer for BandLbfgs {
    fn step(&mut self, space: &BandSpace, force: &[f64], max_step: f64, dr: &mut [f64]) {
        let len = force.len();
        self.fit(len);
        let mut radius = self.radius.unwrap_or(max_step).min(max_step);
        if let Some((step, f_old)) = self.last.take() {
            // A step that increased the force norm was too long: forget and shrink.
            if space.dot(force, force) > space.dot(&f_old, &f_old) {
                self.forget_pairs();
                radius = (0.5 * radius).max(1e-6 * max_step);
            } else {
                radius = (1.5 * radius).min(max_step);
            }
            let mut y = self.vector(len);
            y.iter_mut()
                .zip(f_old.iter().zip(force))
                .for_each(|(d, (a, b))| *d = a - b);
            // Keep only pairs with clearly positive curvature (angle below ~84°).
            if space.dot(&step, &y)
                > 0.1 * space.dot(&step, &step).sqrt() * space.dot(&y, &y).sqrt()
            {
                if self.pairs.len() == self.memory {
                    if let Some((s, y)) = self.pairs.pop_front() {
                        self.spare.extend([s, y]);
                    }
                }
                self.pairs.push_back((step, y));
            } else {
                self.spare.extend([step, y]);
            }
            self.spare.push(f_old);
        }
        self.radius = Some(radius);
        // Two-loop recursion on the "gradient" −F: d = H F.
        let h0 = match self.pairs.back() {
            Some((s, y)) => space.dot(s, y) / space.dot(y, y),
            None => max_step / space.max_block_norm(force).max(f64::MIN_POSITIVE),
        };
        dr.copy_from_slice(force);
        two_loop_in_place(
            &self.pairs,
            dr,
            |a, b| space.dot(a, b),
            |q| q.iter_mut().for_each(|x| *x *= h0),
            &mut self.alphas,
        );
        if space.dot(dr, force) <= 0.0 {
            self.forget_pairs();
            let h = radius / space.max_block_norm(force).max(f64::MIN_POSITIVE);
            dr.iter_mut().zip(force).for_each(|(d, f)| *d = h * f);
        }
        space.cap(dr, radius);
        let (mut step, mut f_now) = (self.vector(len), self.vector(len));
        step.copy_from_slice(dr);
        f_now.copy_from_slice(force);
        self.last = Some((step, f_now));
    }

    fn reset(&mut self) {
        self.forget_pairs();
        if let Some((s, f)) = self.last.take() {
            self.spare.extend([s, f]);
        }
    }

    fn memory(&self) -> Memory {
        let flat = |f: fn(&(Vec<f64>, Vec<f64>)) -> &Vec<f64>| -> Vec<f64> {
            self.pairs
                .iter()
                .flat_map(|p| f(p).iter().copied())
                .collect()
        };
        let (last_step, last_force) = self.last.clone().unwrap_or_default();
        vec![
            ("pairs_s".into(), flat(|p| &p.0)),
            ("pairs_y".into(), flat(|p| &p.1)),
            ("last_step".into(), last_step),
            ("last_force".into(), last_force),
            ("radius".into(), self.radius.into_iter().collect()),
        ]
    }

    fn restore(&mut self, memory: &Memory, len: usize) -> Result<()> {
        let (s, y) = (
            checkpoint::rows(memory, "pairs_s", len)?,
            checkpoint::rows(memory, "pairs_y", len)?,
        );
        if s.len() != y.len() || s.len() > self.memory {
            return Err(NebError::Saved(format!(
                "the band's saved L-BFGS memory has {} steps and {} force changes (at most {} pairs)",
                s.len(),
                y.len(),
                self.memory
            )));
        }
        let last = checkpoint::rows(memory, "last_step", len)?;
        let last_force = checkpoint::rows(memory, "last_force", len)?;
        if last.len() > 1 || last.len() != last_force.len() {
            return Err(NebError::Saved(
                "the band's saved last L-BFGS step does not fit its force".into(),
            ));
        }
        self.pairs = s.into_iter().zip(y).collect();
        self.last = last.into_iter().zip(last_force).next();
        self.radius = checkpoint::optional(memory, "radius")?;
        Ok(())
    }
}
