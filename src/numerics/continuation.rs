//! Pseudo-arclength continuation of a branch of critical points of a
//! one-parameter family of landscapes `E(x; λ)` (Keller 1977; Allgower & Georg,
//! *Introduction to Numerical Continuation Methods*, 1990, ch. 2 and 8), the
//! folds and branch points on it, and branch switching at a branch point.
//!
//! - **Unknowns** `y = (x, λ̂)` with `λ = from + (to − from) λ̂`, so that the
//!   requested range is `λ̂ ∈ [0, 1]`; lengths of `y` are `‖y‖² = xᵀMx + λ̂²`
//!   (`M` the metric), so a step of the branch is measured in the metric of the
//!   coefficients and in fractions of the range.
//! - **Predictor**: a step `Δs` along the branch's unit tangent `t`, the solution
//!   of `J t = (0, 1)` with `J` the bordered Jacobian below and the previous
//!   tangent as its last row (the first: `(0, 1)`, toward `to`).
//! - **Corrector**: Newton's method on `∇E(x; λ) = 0` together with one linear
//!   equation `cᵀx + d λ̂ = b` (the hyperplane through the predicted point
//!   orthogonal to `t`; `c = 0, d = 1` holds the parameter). Each step solves the
//!   bordered system `[[H, ∂∇E/∂λ̂], [cᵀ, d]]` by block elimination with the
//!   banded LU of the Hessian `H` (Keller's bordering, `O(dim · kd²)`) and one
//!   round of iterative refinement. `∂∇E/∂λ̂` is the central difference of the
//!   gradient with step [`LAMBDA_STEP`] in `λ̂` (exact up to rounding where `λ`
//!   enters linearly, as a modulus does); it only steers Newton's steps, so the
//!   converged point solves `∇E = 0` exactly. A point is converged when
//!   `‖∇E‖_{M⁻¹}` is at most `tol` (or [`FLOOR_FACTOR`] × its rounding floor),
//!   within `max_corrector` Newton steps.
//! - **Step control**: a corrector that fails, or a tangent that turns by more
//!   than `acos` [`MIN_COS`], halves `Δs` (the branch stops below `min_step`);
//!   one that converges within [`FAST`] steps lets `Δs` grow by 1.5 up to
//!   `max_step`.
//! - **Stability** at every point: the number of negative eigenvalues of
//!   `H v = μ M v` (Sylvester's inertia of the banded factor) and the lowest
//!   `eigenvalues` of them (spectrum slicing).
//! - **Bifurcations**: a change of that count between two points means an
//!   eigenvalue `μ_j` crossed zero between them (`j` the smaller count). It is
//!   located by the Illinois variant of regula falsi on the arclength `s` of the
//!   corrected points on the hyperplanes `tᵀ(y − y_a) = s`, each a bordered
//!   Newton solve, until the bracket in `λ̂` is below [`LOCATE_TOL`]. It is a
//!   **fold** where `dλ/ds` changes sign across it (the branch turns back: a
//!   minimum meets a saddle), else a **branch point** (as the symmetry-breaking
//!   pitchfork). [`switch`] follows the branch that leaves a branch point along
//!   its critical mode `v`: the corrector on `vᵀM(x − x*) = ±ε`.
//!
//! Knows no pellicle; tested on textbook families.

use crate::numerics::banded::{BandLu, SymBanded};
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::minimize::{gradient_floor, FLOOR_FACTOR};
use crate::numerics::resume::{Flow, STOPPED};
use crate::numerics::slicing::{lowest_modes, resolution};
use crate::numerics::vector::{axpy, dot};

/// Why a branch could not be followed, each kind with its cause.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ContinuationError {
    /// Stopped by its observer at the top of a step ([`Flow::Stop`]), its
    /// state kept to resume it.
    #[error("{}", STOPPED)]
    Stopped,
    /// A saved state that does not fit this branch (a checkpoint of another
    /// run).
    #[error("{0}")]
    Saved(String),
    /// A start the following cannot take: no critical point there, or a
    /// singular point of the branch.
    #[error("{0}")]
    Start(String),
}

/// A one-parameter family of landscapes on one space of coefficients.
pub trait Family: Sync {
    /// The landscape at parameter `lambda`.
    type At: Landscape;
    /// The landscape at `lambda`; `None` where the family has no member there.
    fn at(&self, lambda: f64) -> Option<Self::At>;
}

/// Step in `λ̂` (fractions of the range) of the central difference of the
/// gradient by the parameter.
pub const LAMBDA_STEP: f64 = 1e-5;

/// Corrector steps within which a converged point lets the step grow.
pub const FAST: usize = 3;

/// Least cosine between consecutive unit tangents of an accepted step.
pub const MIN_COS: f64 = 0.9;

/// Width in `λ̂` below which a bifurcation's bracket counts as located.
pub const LOCATE_TOL: f64 = 1e-11;

/// Regula falsi iterations of a bifurcation's location at most.
pub const MAX_LOCATE: usize = 60;

/// How a branch is followed.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The parameter where the branch starts.
    pub from: f64,
    /// The parameter where it ends (`≠ from`): the branch stops with a point at
    /// exactly `to`, or at exactly `from` if it turns back there.
    pub to: f64,
    /// The first arclength step (in `‖y‖`, see the module's documentation).
    pub step: f64,
    /// Steps below this stop the branch.
    pub min_step: f64,
    /// Steps grow to at most this.
    pub max_step: f64,
    /// Points of a branch at most.
    pub max_points: usize,
    /// Corrector tolerance on `‖∇E‖_{M⁻¹}`.
    pub tol: f64,
    /// Newton steps of one corrector at most.
    pub max_corrector: usize,
    /// How many of the lowest eigenvalues each point records.
    pub eigenvalues: usize,
}

impl Settings {
    /// Defaults for the range `from → to`: first step 0.02, steps in
    /// `[1e-9, 0.1]`, 2000 points, tolerance `1e-9`, 12 Newton steps, 4 eigenvalues.
    pub fn new(from: f64, to: f64) -> Self {
        Settings {
            from,
            to,
            step: 0.02,
            min_step: 1e-9,
            max_step: 0.1,
            max_points: 2000,
            tol: 1e-9,
            max_corrector: 12,
            eigenvalues: 4,
        }
    }

    /// `λ` of `λ̂`.
    fn lambda(&self, hat: f64) -> f64 {
        self.from + (self.to - self.from) * hat
    }
}

/// A point of a branch: a critical point of `E(·; λ)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The parameter.
    pub lambda: f64,
    /// The free coefficients.
    pub x: Vec<f64>,
    pub energy: f64,
    /// `‖∇E‖_{M⁻¹}`.
    pub gradient_norm: f64,
    /// Number of negative eigenvalues of `H v = μ M v` (unstable directions).
    pub unstable: usize,
    /// The lowest eigenvalues `μ` of `H v = μ M v`, ascending.
    pub lowest: Vec<f64>,
    /// Newton steps of its corrector.
    pub iterations: usize,
    /// The arclength step that reached it (zero at a branch's first point).
    pub step: f64,
    /// `dλ/ds` of the branch's unit tangent there (`λ` per unit arclength).
    pub slope: f64,
}

/// What kind of bifurcation a located point is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The branch turns back in `λ` (a limit point: a minimum meets a saddle).
    Fold,
    /// Another branch crosses it (the symmetry-breaking pitchfork).
    BranchPoint,
}

impl Kind {
    /// `"fold"` or `"branch point"`.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Fold => "fold",
            Kind::BranchPoint => "branch point",
        }
    }
}

/// A located bifurcation of a branch.
#[derive(Clone, Debug, PartialEq)]
pub struct Bifurcation {
    pub kind: Kind,
    /// Its point in the branch's `points`.
    pub index: usize,
    /// Which eigenvalue crossed zero (0 the lowest).
    pub crossing: usize,
    /// The critical eigenvector (`vᵀMv = 1`): the mode of the crossing eigenvalue.
    pub mode: Vec<f64>,
    /// Regula falsi iterations of the location.
    pub iterations: usize,
    /// The final bracket's width in `λ`.
    pub bracket: f64,
}

/// Why a branch stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// It reached `to` (its last point is at exactly `to`).
    Reached,
    /// It turned back to `from` (its last point is at exactly `from`).
    Returned,
    /// It has `max_points` points.
    MaxPoints,
    /// Its step fell below `min_step` at the last point.
    StepTooSmall,
}

impl Stop {
    /// A short description.
    pub fn describe(&self) -> &'static str {
        match self {
            Stop::Reached => "reached the end of the range",
            Stop::Returned => "turned back to the start of the range",
            Stop::MaxPoints => "stopped at the cap on points",
            Stop::StepTooSmall => {
                "stopped: the step fell below its minimum (no corrector converged)"
            }
        }
    }
}

/// A followed branch.
#[derive(Clone, Debug, PartialEq)]
pub struct Branch {
    pub points: Vec<Point>,
    pub bifurcations: Vec<Bifurcation>,
    pub stop: Stop,
}

/// A branch being followed, at the top of a step: what following it on needs
/// (the current point's Hessian and `∂∇E/∂λ̂` are evaluated again, exactly).
#[derive(Clone, Debug, PartialEq)]
pub struct FollowState {
    /// The points before the current one.
    pub points: Vec<Point>,
    /// The current point and its `λ̂`.
    pub current: Point,
    pub hat: f64,
    /// The unit tangent `(t_x, t_λ̂)` at it.
    pub tangent: (Vec<f64>, f64),
    /// The next arclength step.
    pub step: f64,
    /// The bifurcations located so far.
    pub bifurcations: Vec<Bifurcation>,
}

/// How following a branch begins.
pub type Begin = crate::numerics::resume::Begin<FollowState, Branch>;

/// Sees a branch's points as they are found, and may keep the following's
/// state to resume it (as [`crate::numerics::neb::BandObserver`] does for a
/// band): the defaults start afresh, keep nothing and never stop.
pub trait ContinuationObserver {
    fn point(&mut self, point: &Point);

    /// How the following begins.
    fn begin(&mut self) -> Begin {
        Begin::Fresh
    }

    /// At the top of a step: `state` makes the state there. [`Flow::Stop`]
    /// stops the following with [`ContinuationError::Stopped`].
    fn state(&mut self, _state: &dyn Fn() -> FollowState) -> Flow {
        Flow::Go
    }

    /// The branch the following ends with.
    fn end(&mut self, _branch: &Branch) {}
}

impl ContinuationObserver for crate::numerics::Silent {
    fn point(&mut self, _point: &Point) {}
}

/// A converged point with what the next step needs: its `λ̂`, Hessian and
/// `∂∇E/∂λ̂`.
#[derive(Clone, Debug)]
struct State {
    point: Point,
    hat: f64,
    hessian: SymBanded,
    dg: Vec<f64>,
}

/// A unit tangent `(t_x, t_λ̂)`.
type Tangent = (Vec<f64>, f64);

/// A branch being followed, at the top of a step: the points before the
/// current one, the current point, its unit tangent, the next arclength step
/// and the bifurcations located so far.
struct Walk {
    points: Vec<Point>,
    current: State,
    tangent: Tangent,
    ds: f64,
    bifurcations: Vec<Bifurcation>,
}

impl Walk {
    /// Its state, to resume the following from.
    fn saved(&self) -> FollowState {
        FollowState {
            points: self.points.clone(),
            current: self.current.point.clone(),
            hat: self.current.hat,
            tangent: self.tangent.clone(),
            step: self.ds,
            bifurcations: self.bifurcations.clone(),
        }
    }
}

/// The continuation's problem: the family, the metric, the settings.
struct Problem<'a, F: Family> {
    family: &'a F,
    metric: &'a dyn Metric,
    settings: &'a Settings,
    m: SymBanded,
}

impl<F: Family> Problem<'_, F> {
    /// Energy, gradient, Hessian and `∂∇E/∂λ̂` at `(x, λ̂)`.
    fn evaluate(&self, x: &[f64], hat: f64) -> Option<(f64, Vec<f64>, SymBanded, Vec<f64>)> {
        let s = self.settings;
        let (e, g, h) = self.family.at(s.lambda(hat))?.hessian(x)?;
        let (_, up) = self.family.at(s.lambda(hat + LAMBDA_STEP))?.gradient(x)?;
        let (_, down) = self.family.at(s.lambda(hat - LAMBDA_STEP))?.gradient(x)?;
        let dg = up
            .iter()
            .zip(&down)
            .map(|(u, d)| (u - d) / (2.0 * LAMBDA_STEP))
            .collect();
        Some((e, g, h, dg))
    }

    /// Newton's method from `(x, λ̂)` on `∇E = 0` and `cᵀx + dλ̂ = b`.
    fn correct(
        &self,
        mut x: Vec<f64>,
        mut hat: f64,
        (c, d, b): (&[f64], f64, f64),
    ) -> Option<State> {
        let s = self.settings;
        for it in 0..=s.max_corrector {
            let (e, g, h, dg) = self.evaluate(&x, hat)?;
            let residual = dot(c, &x) + d * hat - b;
            let gnorm = self.metric.dual_norm(&g);
            if !gnorm.is_finite() {
                return None;
            }
            let tol = s
                .tol
                .max(FLOOR_FACTOR * gradient_floor(&h, self.metric, &x));
            let scale = 1.0 + b.abs() + dot(c, &x).abs() + (d * hat).abs();
            if gnorm <= tol && residual.abs() <= 1e-12 * scale {
                let point = self.point(&x, hat, (e, gnorm, &h), it)?;
                return Some(State {
                    point,
                    hat,
                    hessian: h,
                    dg,
                });
            }
            if it == s.max_corrector {
                return None;
            }
            let minus_g: Vec<f64> = g.iter().map(|v| -v).collect();
            let (dx, dh) = bordered_solve(&h, &dg, (c, d), &minus_g, -residual)?;
            x = axpy(&x, 1.0, &dx);
            hat += dh;
        }
        None
    }

    /// The point at `(x, λ̂)` with its stability.
    fn point(
        &self,
        x: &[f64],
        hat: f64,
        (e, gnorm, h): (f64, f64, &SymBanded),
        it: usize,
    ) -> Option<Point> {
        let res = resolution(h, &self.m);
        let unstable = h
            .count_below(&self.m, 0.0)
            .or_else(|| h.count_below(&self.m, -res))?;
        let lowest = lowest_modes(h, &self.m, self.settings.eigenvalues, res)?
            .into_iter()
            .map(|mode| mode.lambda)
            .collect();
        Some(Point {
            lambda: self.settings.lambda(hat),
            x: x.to_vec(),
            energy: e,
            gradient_norm: gnorm,
            unstable,
            lowest,
            iterations: it,
            step: 0.0,
            slope: 0.0,
        })
    }

    /// The unit tangent at `state`, oriented along `prev` (`J t = (0, 1)` with
    /// `prev` as the bordering row).
    fn tangent(&self, state: &State, prev: (&[f64], f64)) -> Option<Tangent> {
        let c = self.metric.lower(prev.0);
        let zero = vec![0.0; state.point.x.len()];
        let (t, th) = bordered_solve(&state.hessian, &state.dg, (&c, prev.1), &zero, 1.0)?;
        let n = (self.metric.dot(&t, &t) + th * th).sqrt();
        (n.is_finite() && n > 0.0).then(|| (t.iter().map(|v| v / n).collect(), th / n))
    }

    /// The corrected point at arclength `s` from `a` along `t` (on the
    /// hyperplane orthogonal to `t` there).
    fn along(&self, a: &State, t: &Tangent, s: f64) -> Option<State> {
        let xp = axpy(&a.point.x, s, &t.0);
        let hp = a.hat + s * t.1;
        let c = self.metric.lower(&t.0);
        let b = dot(&c, &xp) + t.1 * hp;
        self.correct(xp, hp, (&c, t.1, b))
    }

    /// The corrected point at `λ̂ = hat` from the linear interpolation between
    /// `a` and `b` there.
    fn at_hat(&self, a: &State, b: &State, hat: f64) -> Option<State> {
        let w = (hat - a.hat) / (b.hat - a.hat);
        let x: Vec<f64> = a
            .point
            .x
            .iter()
            .zip(&b.point.x)
            .map(|(p, q)| p + w * (q - p))
            .collect();
        let zero = vec![0.0; x.len()];
        self.correct(x, hat, (&zero, 1.0, hat))
    }

    /// The eigenvalue `j` (ascending) of `state`'s pencil.
    fn eigenvalue(&self, state: &State, j: usize) -> Option<(f64, Vec<f64>)> {
        let res = resolution(&state.hessian, &self.m);
        let mut modes = lowest_modes(&state.hessian, &self.m, j + 1, res)?;
        let mode = modes.pop().filter(|_| modes.len() == j)?;
        Some((mode.lambda, mode.v))
    }

    /// The point between `a` (arclength 0 along `t`) and `b` (arclength `ds`)
    /// where eigenvalue `j` vanishes, by the Illinois regula falsi on the
    /// arclength; with its critical mode, the iterations and the final bracket
    /// in `λ̂`.
    fn locate(
        &self,
        a: &State,
        b: &State,
        t: &Tangent,
        ds: f64,
        j: usize,
    ) -> Option<(State, Vec<f64>, usize, f64)> {
        let (mut s0, mut f0) = (0.0, self.eigenvalue(a, j)?.0);
        let (mut s1, mut f1) = (ds, self.eigenvalue(b, j)?.0);
        let (mut h0, mut h1) = (a.hat, b.hat);
        let mut best = b.clone();
        for it in 1..=MAX_LOCATE {
            let s = if f1 != f0 {
                s1 - f1 * (s1 - s0) / (f1 - f0)
            } else {
                0.5 * (s0 + s1)
            };
            let s = if s > s0.min(s1) && s < s0.max(s1) {
                s
            } else {
                0.5 * (s0 + s1)
            };
            let state = self.along(a, t, s)?;
            let (f, mode) = self.eigenvalue(&state, j)?;
            if f * f1 < 0.0 {
                (s0, f0, h0) = (s1, f1, h1);
            } else {
                f0 *= 0.5;
            }
            (s1, f1, h1) = (s, f, state.hat);
            best = state;
            let bracket = (h1 - h0).abs();
            if f == 0.0 || bracket <= LOCATE_TOL || (s1 - s0).abs() <= 1e-15 * ds {
                return Some((best, mode, it, bracket));
            }
        }
        let mode = self.eigenvalue(&best, j)?.1;
        Some((best, mode, MAX_LOCATE, (h1 - h0).abs()))
    }

    /// Follows the branch from `start` along `tangent`, after the points
    /// `points` already on it (the first branch: none; a switched branch: its
    /// branch point).
    fn follow(
        &self,
        points: Vec<Point>,
        start: State,
        tangent: Tangent,
        observer: &mut dyn ContinuationObserver,
    ) -> Result<Branch, ContinuationError> {
        let s = self.settings;
        let signed = s.to - s.from;
        let mut walk = match observer.begin() {
            Begin::Done(branch) => {
                self.check(&branch.points, &branch.bifurcations, &start.point.x)?;
                return Ok(branch);
            }
            Begin::Resume(st) => self.resume(st, &start.point.x)?,
            Begin::Fresh => {
                let mut current = start;
                current.point.slope = tangent.1 * signed;
                observer.point(&current.point);
                Walk {
                    points,
                    current,
                    tangent,
                    ds: s.step,
                    bifurcations: vec![],
                }
            }
        };
        let stop = loop {
            let state = || walk.saved();
            if observer.state(&state) == Flow::Stop {
                return Err(ContinuationError::Stopped);
            }
            if walk.points.len() + 1 >= s.max_points {
                break Stop::MaxPoints;
            }
            let ds = walk.ds;
            let Some((mut next, next_tangent)) = self.step(&walk.current, &walk.tangent, ds) else {
                walk.ds *= 0.5;
                if walk.ds < s.min_step {
                    break Stop::StepTooSmall;
                }
                continue;
            };
            next.point.step = ds;
            next.point.slope = next_tangent.1 * signed;
            let found = self.bifurcation_between(&walk, &next, &next_tangent);
            let end = range_end(next.hat);
            let last = end
                .as_ref()
                .map(|(hat, _)| self.at_hat(&walk.current, &next, *hat));
            walk.points.push(walk.current.point);
            if let Some((point, mut bifurcation)) = found {
                bifurcation.index = walk.points.len();
                observer.point(&point);
                walk.points.push(point);
                walk.bifurcations.push(bifurcation);
            }
            if let (Some((_, stop)), Some(last)) = (end, last) {
                if let Some(mut last) = last {
                    last.point.step = ds;
                    last.point.slope = next.point.slope;
                    observer.point(&last.point);
                    walk.points.push(last.point);
                }
                return Ok(finish(walk.points, walk.bifurcations, stop, observer));
            }
            observer.point(&next.point);
            if next.point.iterations <= FAST {
                walk.ds = (1.5 * ds).min(s.max_step);
            }
            walk.current = next;
            walk.tangent = next_tangent;
        };
        walk.points.push(walk.current.point);
        Ok(finish(walk.points, walk.bifurcations, stop, observer))
    }

    /// The walk resumed from the saved state `st`, its current point's Hessian
    /// and `∂∇E/∂λ̂` evaluated again; refuses a state that does not fit a
    /// branch whose points have the dimension of `x`.
    fn resume(&self, st: FollowState, x: &[f64]) -> Result<Walk, ContinuationError> {
        self.check(&st.points, &st.bifurcations, x)?;
        if st.current.x.len() != x.len() || st.tangent.0.len() != st.current.x.len() {
            return Err(ContinuationError::Saved(
                "the branch's saved state does not fit this branch (another dimension)".into(),
            ));
        }
        let (_, _, hessian, dg) = self.evaluate(&st.current.x, st.hat).ok_or_else(|| {
            ContinuationError::Saved(
                "the branch's saved point is outside the family's landscapes".into(),
            )
        })?;
        let current = State {
            point: st.current,
            hat: st.hat,
            hessian,
            dg,
        };
        Ok(Walk {
            points: st.points,
            current,
            tangent: st.tangent,
            ds: st.step,
            bifurcations: st.bifurcations,
        })
    }

    /// The corrected point at arclength `ds` from `current` along `tangent`
    /// and its unit tangent, if the corrector converges and the tangent turns
    /// by at most `acos` [`MIN_COS`].
    fn step(&self, current: &State, tangent: &Tangent, ds: f64) -> Option<(State, Tangent)> {
        self.along(current, tangent, ds).and_then(|st| {
            let t = self.tangent(&st, (&tangent.0, tangent.1))?;
            let cos = self.metric.dot(&t.0, &tangent.0) + t.1 * tangent.1;
            (cos >= MIN_COS).then_some((st, t))
        })
    }

    /// The bifurcation between the walk's current point and `next` (with its
    /// tangent `next_tangent`, a step of `walk.ds` on), if the number of
    /// unstable directions changes between them and the located point lies in
    /// the range: the located point (its step the arclength from the current
    /// point along the tangent) and the bifurcation (its `index` still 0).
    fn bifurcation_between(
        &self,
        walk: &Walk,
        next: &State,
        next_tangent: &Tangent,
    ) -> Option<(Point, Bifurcation)> {
        let (current, tangent) = (&walk.current, &walk.tangent);
        if next.point.unstable == current.point.unstable {
            return None;
        }
        let s = self.settings;
        let (span, signed) = ((s.to - s.from).abs(), s.to - s.from);
        let j = next.point.unstable.min(current.point.unstable);
        let (mut at, mode, iterations, bracket) =
            self.locate(current, next, tangent, walk.ds, j)?;
        if let Some(t) = self.tangent(&at, (&tangent.0, tangent.1)) {
            at.point.slope = t.1 * signed;
        }
        at.point.step = self
            .metric
            .dot(&axpy(&at.point.x, -1.0, &current.point.x), &tangent.0)
            + (at.hat - current.hat) * tangent.1;
        let kind = if tangent.1 * next_tangent.1 < 0.0 {
            Kind::Fold
        } else {
            Kind::BranchPoint
        };
        (0.0..=1.0).contains(&at.hat).then(|| {
            let bifurcation = Bifurcation {
                kind,
                index: 0,
                crossing: j,
                mode,
                iterations,
                bracket: bracket * span,
            };
            (at.point, bifurcation)
        })
    }

    /// Refuses saved `points` and `bifurcations` that do not fit a branch whose
    /// points have the dimension of `x`.
    fn check(
        &self,
        points: &[Point],
        bifurcations: &[Bifurcation],
        x: &[f64],
    ) -> Result<(), ContinuationError> {
        let fits = points.iter().all(|p| p.x.len() == x.len())
            && bifurcations
                .iter()
                .all(|b| b.index < points.len() && b.mode.len() == x.len());
        if fits {
            Ok(())
        } else {
            Err(ContinuationError::Saved("the branch's saved state does not fit this branch (another dimension, or a bifurcation past its points)".into()))
        }
    }
}

/// Where a step to `λ̂ = hat` leaves the range: `λ̂ = 1` past its end, `λ̂ = 0`
/// back past its start, with why the branch stops there; `None` inside it.
fn range_end(hat: f64) -> Option<(f64, Stop)> {
    if hat > 1.0 {
        Some((1.0, Stop::Reached))
    } else if hat < 0.0 {
        Some((0.0, Stop::Returned))
    } else {
        None
    }
}

/// The branch of `points` and `bifurcations`, stopped for `stop`, shown to the
/// observer's end.
fn finish(
    points: Vec<Point>,
    bifurcations: Vec<Bifurcation>,
    stop: Stop,
    observer: &mut dyn ContinuationObserver,
) -> Branch {
    let branch = Branch {
        points,
        bifurcations,
        stop,
    };
    observer.end(&branch);
    branch
}

/// Solves the bordered system `[[H, f], [cᵀ, d]] (z, ζ) = (r, ρ)` by block
/// elimination with the banded LU of `H`, plus one round of iterative
/// refinement; `None` if `H` is singular to working precision or the Schur
/// complement vanishes.
fn bordered_solve(
    h: &SymBanded,
    f: &[f64],
    (c, d): (&[f64], f64),
    r: &[f64],
    rho: f64,
) -> Option<(Vec<f64>, f64)> {
    let lu = h.lu()?;
    let w = lu.solve(f);
    let schur = d - dot(c, &w);
    if schur == 0.0 || !schur.is_finite() {
        return None;
    }
    let eliminate = |lu: &BandLu, r: &[f64], rho: f64| {
        let v = lu.solve(r);
        let zeta = (rho - dot(c, &v)) / schur;
        (axpy(&v, -zeta, &w), zeta)
    };
    let (mut z, mut zeta) = eliminate(&lu, r, rho);
    let hz = h.mul_vec(&z);
    let r1: Vec<f64> = r
        .iter()
        .zip(&hz)
        .zip(f)
        .map(|((r, hz), f)| r - hz - f * zeta)
        .collect();
    let rho1 = rho - dot(c, &z) - d * zeta;
    let (dz, dzeta) = eliminate(&lu, &r1, rho1);
    z = axpy(&z, 1.0, &dz);
    zeta += dzeta;
    (z.iter().all(|v| v.is_finite()) && zeta.is_finite()).then_some((z, zeta))
}

/// Follows the branch of critical points through the critical point nearest
/// `x0` at `λ = settings.from` toward `settings.to`. Fails if the corrector
/// finds no critical point at `from` from `x0`, or the branch has no tangent
/// there (a singular start).
pub fn follow<F: Family>(
    family: &F,
    metric: &dyn Metric,
    settings: &Settings,
    x0: &[f64],
    observer: &mut dyn ContinuationObserver,
) -> Result<Branch, ContinuationError> {
    let problem = Problem::new(family, metric, settings, x0.len());
    let zero = vec![0.0; x0.len()];
    let start = problem.correct(x0.to_vec(), 0.0, (&zero, 1.0, 0.0)).ok_or_else(|| {
        ContinuationError::Start(format!(
            "no critical point found from the start at {}: Newton's method did not reach ‖∇E‖ ≤ {:e} in {} steps",
            settings.from, settings.tol, settings.max_corrector
        ))
    })?;
    let tangent = problem
        .tangent(&start, (&zero, 1.0))
        .ok_or_else(|| ContinuationError::Start("the start is a singular point of the branch (a fold or branch point): start a little away from it".into()))?;
    problem.follow(vec![], start, tangent, observer)
}

/// The critical point nearest `x0` at the parameter `lambda` (Newton's method at
/// fixed `λ`, `settings.tol` and `settings.max_corrector` as for a branch's
/// corrector).
pub fn critical_point<F: Family>(
    family: &F,
    metric: &dyn Metric,
    settings: &Settings,
    x0: &[f64],
    lambda: f64,
) -> Option<Point> {
    let problem = Problem::new(family, metric, settings, x0.len());
    let hat = (lambda - settings.from) / (settings.to - settings.from);
    let zero = vec![0.0; x0.len()];
    problem
        .correct(x0.to_vec(), hat, (&zero, 1.0, hat))
        .map(|s| s.point)
}

/// Follows the branch that leaves the branch point `bifurcation` of `branch`
/// along its critical mode, to the side `direction` (`+1` or `−1`): its first
/// point is the corrected point on `vᵀM(x − x*) = ±ε` (`ε` the settings' first
/// step, halved up to 8 times until a corrector converges). `Ok(None)` if none
/// does; an error if the observer stops the following or gives it a state that
/// does not fit.
pub fn switch<F: Family>(
    family: &F,
    metric: &dyn Metric,
    settings: &Settings,
    (branch, bifurcation): (&Branch, &Bifurcation),
    direction: f64,
    observer: &mut dyn ContinuationObserver,
) -> Result<Option<Branch>, ContinuationError> {
    let at = &branch.points[bifurcation.index];
    let problem = Problem::new(family, metric, settings, at.x.len());
    let hat = (at.lambda - settings.from) / (settings.to - settings.from);
    let v = &bifurcation.mode;
    let c = metric.lower(v);
    let mut eps = settings.step;
    for _ in 0..=8 {
        let xp = axpy(&at.x, direction * eps, v);
        let b = dot(&c, &at.x) + direction * eps;
        if let Some(first) = problem.correct(xp, hat, (&c, 0.0, b)) {
            let dx = axpy(&first.point.x, -1.0, &at.x);
            let dh = first.hat - hat;
            let n = (metric.dot(&dx, &dx) + dh * dh).sqrt();
            let secant: Vec<f64> = dx.iter().map(|v| v / n).collect();
            let Some(tangent) = problem.tangent(&first, (&secant, dh / n)) else {
                return Ok(None);
            };
            let mut start = first;
            start.point.step = n;
            return problem
                .follow(vec![at.clone()], start, tangent, observer)
                .map(Some);
        }
        eps *= 0.5;
    }
    Ok(None)
}

impl<'a, F: Family> Problem<'a, F> {
    fn new(family: &'a F, metric: &'a dyn Metric, settings: &'a Settings, dim: usize) -> Self {
        Problem {
            family,
            metric,
            settings,
            m: metric.banded(dim),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::metric::Euclidean;
    use crate::numerics::Silent;

    /// `E(x, y; λ) = x⁴/4 − x²/2 − λx + (1 + x²) y²/2`: critical points `y = 0`,
    /// `x³ − x = λ`; folds at `x = ∓1/√3`, `λ = ±2/(3√3)`.
    struct Tilted(f64);

    /// `E(x, y; λ) = x⁴/4 − λx²/2 + (y − x²)²/2`: the branch `x = y = 0` and, for
    /// `λ > 0`, the mirror branches `x = ±√λ, y = λ` with `E = −λ²/4`.
    struct Pitchfork(f64);

    fn two_by_two(h: [f64; 3]) -> SymBanded {
        let mut m = SymBanded::zeros(2, 1);
        m.add(0, 0, h[0]);
        m.add(0, 1, h[1]);
        m.add(1, 1, h[2]);
        m
    }

    impl Landscape for Tilted {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&self, p: &[f64]) -> Option<f64> {
            let (x, y, l) = (p[0], p[1], self.0);
            Some(x.powi(4) / 4.0 - x * x / 2.0 - l * x + (1.0 + x * x) * y * y / 2.0)
        }
        fn gradient(&self, p: &[f64]) -> Option<(f64, Vec<f64>)> {
            let (x, y, l) = (p[0], p[1], self.0);
            let g = vec![x.powi(3) - x - l + x * y * y, (1.0 + x * x) * y];
            Some((self.energy(p)?, g))
        }
        fn hessian(&self, p: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
            let (x, y) = (p[0], p[1]);
            let (e, g) = self.gradient(p)?;
            Some((
                e,
                g,
                two_by_two([3.0 * x * x - 1.0 + y * y, 2.0 * x * y, 1.0 + x * x]),
            ))
        }
    }

    impl Landscape for Pitchfork {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&self, p: &[f64]) -> Option<f64> {
            let (x, y, l) = (p[0], p[1], self.0);
            Some(x.powi(4) / 4.0 - l * x * x / 2.0 + (y - x * x).powi(2) / 2.0)
        }
        fn gradient(&self, p: &[f64]) -> Option<(f64, Vec<f64>)> {
            let (x, y, l) = (p[0], p[1], self.0);
            let g = vec![x.powi(3) - l * x - 2.0 * x * (y - x * x), y - x * x];
            Some((self.energy(p)?, g))
        }
        fn hessian(&self, p: &[f64]) -> Option<(f64, Vec<f64>, SymBanded)> {
            let (x, y, l) = (p[0], p[1], self.0);
            let (e, g) = self.gradient(p)?;
            let hxx = 3.0 * x * x - l - 2.0 * y + 6.0 * x * x;
            Some((e, g, two_by_two([hxx, -2.0 * x, 1.0])))
        }
    }

    struct TiltedFamily;
    impl Family for TiltedFamily {
        type At = Tilted;
        fn at(&self, lambda: f64) -> Option<Tilted> {
            Some(Tilted(lambda))
        }
    }

    struct PitchforkFamily;
    impl Family for PitchforkFamily {
        type At = Pitchfork;
        fn at(&self, lambda: f64) -> Option<Pitchfork> {
            Some(Pitchfork(lambda))
        }
    }

    /// The least-squares slope of `log y` against `log x`.
    fn log_slope(points: &[(f64, f64)]) -> f64 {
        let n = points.len() as f64;
        let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|(x, y)| (x.ln(), y.ln())).unzip();
        let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
        let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
        let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
        sxy / sxx
    }

    #[test]
    fn the_tilted_double_well_has_two_folds_located_to_1e_8() {
        let settings = Settings::new(-1.0, 1.0);
        let branch = follow(
            &TiltedFamily,
            &Euclidean,
            &settings,
            &[-1.3, 0.1],
            &mut Silent,
        )
        .unwrap();
        assert_eq!(branch.stop, Stop::Reached);
        let fold = 2.0 / (3.0 * 3f64.sqrt());
        let kinds: Vec<(Kind, usize)> = branch
            .bifurcations
            .iter()
            .map(|b| (b.kind, b.crossing))
            .collect();
        assert_eq!(
            kinds,
            [(Kind::Fold, 0), (Kind::Fold, 0)],
            "{:?}",
            branch.bifurcations
        );
        for (b, (lambda, x)) in branch
            .bifurcations
            .iter()
            .zip([(fold, -1.0 / 3f64.sqrt()), (-fold, 1.0 / 3f64.sqrt())])
        {
            let p = &branch.points[b.index];
            assert!(
                (p.lambda - lambda).abs() < 1e-8,
                "fold at {} against {lambda}",
                p.lambda
            );
            assert!(
                (p.x[0] - x).abs() < 1e-4,
                "fold at x = {} against {x}",
                p.x[0]
            );
            assert!(p.slope.abs() < 1e-4, "dλ/ds = {} at a fold", p.slope);
            assert!(p.lowest[0].abs() < 1e-8, "{:?}", p.lowest);
        }
        // every point is a critical point, minima outside the folds, saddles between
        for p in &branch.points {
            let x = p.x[0];
            assert!(
                (x.powi(3) - x - p.lambda).abs() < 1e-9 && p.x[1].abs() < 1e-9,
                "{p:?}"
            );
            let expected = usize::from(3.0 * x * x < 1.0);
            if (3.0 * x * x - 1.0).abs() > 1e-6 {
                assert_eq!(p.unstable, expected, "{p:?}");
            }
        }
        let last = branch.points.last().unwrap();
        assert_eq!(last.lambda, 1.0);
        assert!((last.x[0] - 1.324717957244746).abs() < 1e-9, "{last:?}");
    }

    #[test]
    fn the_barrier_vanishes_with_exponent_3_2_at_a_fold() {
        let settings = Settings::new(-1.0, 1.0);
        let fold = 2.0 / (3.0 * 3f64.sqrt());
        let xc = -1.0 / 3f64.sqrt();
        let barriers: Vec<(f64, f64)> = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4]
            .iter()
            .map(|&d| {
                let lambda = fold - d;
                let offset = (d / (3.0 * xc.abs())).sqrt();
                let at = |x: f64| {
                    critical_point(&TiltedFamily, &Euclidean, &settings, &[x, 0.0], lambda).unwrap()
                };
                let (minimum, saddle) = (at(xc - offset), at(xc + offset));
                assert_eq!((minimum.unstable, saddle.unstable), (0, 1));
                (d, saddle.energy - minimum.energy)
            })
            .collect();
        let slope = log_slope(&barriers);
        assert!((slope - 1.5).abs() < 0.05, "exponent {slope}: {barriers:?}");
    }

    /// The pitchfork's trivial branch from `x = 0` over `λ ∈ [−1, 1]`, with
    /// its settings (small steps, so that the side branches are resolved).
    fn pitchfork_branch() -> (Settings, Branch) {
        let settings = Settings {
            step: 1e-3,
            max_step: 0.02,
            ..Settings::new(-1.0, 1.0)
        };
        let branch = follow(
            &PitchforkFamily,
            &Euclidean,
            &settings,
            &[0.0, 0.0],
            &mut Silent,
        )
        .unwrap();
        (settings, branch)
    }

    #[test]
    fn the_pitchfork_is_located_and_its_branches_grow_as_a_square_root() {
        let (settings, branch) = pitchfork_branch();
        assert_eq!(branch.stop, Stop::Reached);
        assert_eq!(branch.bifurcations.len(), 1, "{:?}", branch.bifurcations);
        let b = &branch.bifurcations[0];
        assert_eq!(b.kind, Kind::BranchPoint);
        let at = &branch.points[b.index];
        assert!(at.lambda.abs() < 1e-8, "branch point at {}", at.lambda);
        assert!(b.mode[0].abs() > 1.0 - 1e-6, "critical mode {:?}", b.mode);
        let mut ends = vec![];
        for direction in [1.0, -1.0] {
            let side = switch(
                &PitchforkFamily,
                &Euclidean,
                &settings,
                (&branch, b),
                direction,
                &mut Silent,
            )
            .unwrap()
            .unwrap();
            assert_eq!(side.stop, Stop::Reached, "{:?}", side.stop);
            for p in &side.points[1..] {
                assert!(p.lambda > 0.0 && p.x[0] * direction > 0.0, "{p:?}");
                assert!(
                    (p.energy + p.lambda * p.lambda / 4.0).abs() < 1e-12,
                    "{p:?}"
                );
                assert_eq!(p.unstable, 0);
            }
            let near: Vec<(f64, f64)> = side.points[1..]
                .iter()
                .filter(|p| p.lambda < 0.1)
                .map(|p| (p.lambda - at.lambda, p.x[0].abs()))
                .collect();
            assert!(near.len() >= 3, "{near:?}");
            let slope = log_slope(&near);
            assert!((slope - 0.5).abs() < 0.05, "exponent {slope}");
            ends.push(side.points.last().unwrap().x[0]);
        }
        assert!(
            (ends[0] - 1.0).abs() < 1e-9 && (ends[1] + 1.0).abs() < 1e-9,
            "{ends:?}"
        );
    }

    /// Stops following at the first top of step `at`, keeping the state.
    struct StopAt {
        at: usize,
        tops: usize,
        kept: Option<FollowState>,
    }

    impl ContinuationObserver for StopAt {
        fn point(&mut self, _: &Point) {}

        fn state(&mut self, state: &dyn Fn() -> FollowState) -> Flow {
            self.tops += 1;
            if self.tops == self.at {
                self.kept = Some(state());
                return Flow::Stop;
            }
            Flow::Go
        }
    }

    /// Begins following as it says.
    struct BeginWith(Option<Begin>);

    impl ContinuationObserver for BeginWith {
        fn point(&mut self, _: &Point) {}

        fn begin(&mut self) -> Begin {
            self.0.take().unwrap_or(Begin::Fresh)
        }
    }

    /// A branch stopped at any step (before, at and after its folds; on a
    /// switched branch too) and continued from the state it kept is the
    /// branch followed without a stop, to the bit; a finished branch given back
    /// is returned as it is; a state of another dimension is refused.
    #[test]
    fn a_branch_stopped_and_resumed_is_the_uninterrupted_branch() {
        let settings = Settings::new(-1.0, 1.0);
        let run = |obs: &mut dyn ContinuationObserver| {
            follow(&TiltedFamily, &Euclidean, &settings, &[-1.3, 0.1], obs)
        };
        let whole = run(&mut Silent).unwrap();
        let mut tops = StopAt {
            at: usize::MAX,
            tops: 0,
            kept: None,
        };
        run(&mut tops).unwrap();
        assert!(tops.tops > 20, "{} steps", tops.tops);
        for at in 1..=tops.tops {
            let mut stop = StopAt {
                at,
                tops: 0,
                kept: None,
            };
            assert_eq!(run(&mut stop).unwrap_err(), ContinuationError::Stopped);
            let state = stop.kept.unwrap();
            let resumed = run(&mut BeginWith(Some(Begin::Resume(state)))).unwrap();
            assert!(resumed == whole, "stopped at step {at} of {}", tops.tops);
        }
        let again = run(&mut BeginWith(Some(Begin::Done(whole.clone())))).unwrap();
        assert!(again == whole);
        let mut stop = StopAt {
            at: 3,
            tops: 0,
            kept: None,
        };
        let _ = run(&mut stop);
        let mut other = stop.kept.unwrap();
        other.current.x.push(0.0);
        let err = run(&mut BeginWith(Some(Begin::Resume(other)))).unwrap_err();
        assert!(
            matches!(&err, ContinuationError::Saved(m) if m.contains("does not fit")),
            "{err}"
        );
        // a side branch of the pitchfork
        let (settings, branch) = pitchfork_branch();
        let b = &branch.bifurcations[0];
        let side = |obs: &mut dyn ContinuationObserver| {
            switch(
                &PitchforkFamily,
                &Euclidean,
                &settings,
                (&branch, b),
                1.0,
                obs,
            )
        };
        let whole = side(&mut Silent).unwrap().unwrap();
        for at in [1, 2, 10, 40] {
            let mut stop = StopAt {
                at,
                tops: 0,
                kept: None,
            };
            assert_eq!(side(&mut stop).unwrap_err(), ContinuationError::Stopped);
            let resumed = side(&mut BeginWith(Some(Begin::Resume(stop.kept.unwrap()))))
                .unwrap()
                .unwrap();
            assert!(resumed == whole, "side branch stopped at step {at}");
        }
    }
}
