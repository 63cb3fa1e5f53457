//! Limited-memory BFGS on a [`Landscape`], as an argmin [`Solver`], with a
//! backtracking line search that evaluates only energies at trial points, so a trial
//! outside the landscape's domain is simply shortened.

use super::norms::Norms;
use super::problem::LandscapeProblem;
use crate::numerics::landscape::Landscape;
use crate::numerics::metric::Metric;
use crate::numerics::vector::{dot, two_loop};
use argmin::core::{Error, IterState, Problem, Solver, TerminationReason, TerminationStatus, KV};
use argmin::kv;
use std::collections::VecDeque;

/// The iteration state of [`Lbfgs`].
pub type LbfgsState = IterState<Vec<f64>, Vec<f64>, (), (), (), f64>;

/// Armijo constant of the sufficient-decrease condition.
const ARMIJO: f64 = 1e-4;
/// Step-length halvings before the line search gives up.
const MAX_BACKTRACKS: usize = 60;

/// L-BFGS with `memory` correction pairs (Nocedal & Wright, Algorithm 7.4) in the
/// step norm `A` of [`Norms`]: the initial inverse Hessian is `γ A⁻¹`,
/// `γ = sᵀy / yᵀA⁻¹y`, so the first step is steepest descent in that norm. A pair
/// with `yᵀs ≤ 1e-12 ‖y‖_{A⁻¹} ‖s‖_A` is skipped, so the implicit inverse Hessian
/// stays positive definite and every direction is a descent direction. Each step
/// is at most `max_step` long (step norm); it stops when `‖∇Π‖_{M⁻¹} ≤
/// gradient_tol` (residual norm).
#[derive(Clone, Debug)]
pub struct Lbfgs {
    memory: usize,
    max_step: f64,
    gradient_tol: f64,
    norms: Norms,
    pairs: VecDeque<(Vec<f64>, Vec<f64>)>,
    stalled: bool,
}

impl Lbfgs {
    /// A solver keeping `memory` pairs, with steps of at most `max_step` (step
    /// norm), that stops when `‖∇Π‖_{M⁻¹} ≤ gradient_tol`.
    pub fn new(memory: usize, max_step: f64, gradient_tol: f64, norms: Norms) -> Self {
        Lbfgs {
            memory,
            max_step,
            gradient_tol,
            norms,
            pairs: VecDeque::new(),
            stalled: false,
        }
    }

    /// The two-loop recursion: `−H_k g`.
    fn direction(&self, g: &[f64]) -> Vec<f64> {
        let step = &self.norms.step;
        let initial = |q: Vec<f64>| {
            let mut q = step.raise(&q);
            if let Some((s, y)) = self.pairs.back() {
                let gamma = dot(s, y) / dot(y, &step.raise(y));
                q.iter_mut().for_each(|qi| *qi *= gamma);
            }
            q
        };
        two_loop(&self.pairs, g, dot, initial)
            .iter()
            .map(|x| -x)
            .collect()
    }
}

impl<L: Landscape + ?Sized> Solver<LandscapeProblem<'_, L>, LbfgsState> for Lbfgs {
    fn name(&self) -> &str {
        "L-BFGS"
    }

    fn init(
        &mut self,
        problem: &mut Problem<LandscapeProblem<'_, L>>,
        mut state: LbfgsState,
    ) -> Result<(LbfgsState, Option<KV>), Error> {
        let x = state
            .take_param()
            .ok_or_else(|| Error::msg("no initial guess"))?;
        let (f, g) = problem
            .problem("gradient_count", |p| Ok(p.0.gradient(&x)))?
            .ok_or_else(|| Error::msg("the initial guess is not an admissible shape"))?;
        Ok((state.param(x).cost(f).gradient(g), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<LandscapeProblem<'_, L>>,
        mut state: LbfgsState,
    ) -> Result<(LbfgsState, Option<KV>), Error> {
        let lost = || Error::msg("the L-BFGS state lost its point or gradient");
        let x = state.take_param().ok_or_else(lost)?;
        let g = state.take_gradient().ok_or_else(lost)?;
        let f = state.get_cost();
        let mut d = self.direction(&g);
        if dot(&d, &g) >= 0.0 {
            // Cannot happen with positive pairs, but rounding: restart from steepest descent.
            self.pairs.clear();
            d = self.norms.step.raise(&g).iter().map(|x| -x).collect();
        }
        let slope = dot(&d, &g);
        let mut alpha = (self.max_step / self.norms.step.norm(&d)).min(1.0);
        for _ in 0..MAX_BACKTRACKS {
            let trial: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + alpha * b).collect();
            let ft = problem.problem("cost_count", |p| Ok(p.0.energy(&trial)))?;
            if let Some(ft) = ft.filter(|ft| *ft <= f + ARMIJO * alpha * slope) {
                let (_, gt) = problem
                    .problem("gradient_count", |p| Ok(p.0.gradient(&trial)))?
                    .ok_or_else(|| {
                        Error::msg("the gradient is undefined at an admissible shape")
                    })?;
                let s: Vec<f64> = trial.iter().zip(&x).map(|(a, b)| a - b).collect();
                let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
                if dot(&y, &s) > 1e-12 * self.norms.step.dual_norm(&y) * self.norms.step.norm(&s) {
                    if self.pairs.len() == self.memory {
                        self.pairs.pop_front();
                    }
                    self.pairs.push_back((s, y));
                }
                let kv = kv!("gradient_norm" => self.norms.residual.dual_norm(&gt); "step" => alpha * self.norms.step.norm(&d););
                return Ok((state.param(trial).cost(ft).gradient(gt), Some(kv)));
            }
            alpha *= 0.5;
        }
        self.stalled = true;
        Ok((state.param(x).cost(f).gradient(g), None))
    }

    fn terminate(&mut self, state: &LbfgsState) -> TerminationStatus {
        if state
            .get_gradient()
            .map(|g| self.norms.residual.dual_norm(g))
            .unwrap_or(f64::INFINITY)
            <= self.gradient_tol
        {
            return TerminationStatus::Terminated(TerminationReason::SolverConverged);
        }
        if self.stalled {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(format!(
                "no progress: the line search found no decrease in {MAX_BACKTRACKS} halvings"
            )));
        }
        TerminationStatus::NotTerminated
    }
}
