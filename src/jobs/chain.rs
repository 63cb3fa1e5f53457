//! Paths through intermediate minima. A converged band between two minima may pass
//! a third: an interior image whose energy is below both its neighbours', and which
//! relaxes downhill to a minimum distinct from the band's ends. The band is then split
//! there and each part relaxed as a band of its own (started from its part of the
//! old band), recursively, up to [`MAX_SEGMENTS`] parts: the result is a chain
//! minimum → saddle → minimum → … → minimum, every saddle refined and checked.

use crate::error::Result;
use crate::jobs::transition::{self, Endpoint, Transition};
use crate::model::Model;
use crate::numerics::metric::Metric;
use crate::numerics::neb::profile::profile;
use crate::numerics::neb::{self, Band, BandObserver, HistoryRow};
use crate::numerics::Silent;
use crate::scene::Scene;

/// The most bands a chain is split into.
pub const MAX_SEGMENTS: usize = 16;

/// A relaxed image counts as a new minimum when its metric distance to every
/// minimum already known exceeds this fraction of the band's arclength.
pub const DISTINCT: f64 = 1e-3;

/// What a chain asks of its model: the band's metric, a band between two
/// minima (from a start where given, see [`transition::run`]), a minimum
/// relaxed from an image (refused unless certified), and how many movable
/// images a segment gets. The axisymmetric model's is [`Axisymmetric`]; the
/// surface model's is in [`crate::jobs::surface_band`].
pub trait Segments {
    /// The band's metric.
    fn metric(&self) -> &dyn Metric;
    /// The band from `a` to `b`, from `initial` where given, analysed.
    fn band(
        &self,
        a: &Endpoint,
        b: &Endpoint,
        initial: Option<Vec<Vec<f64>>>,
        observer: &mut dyn BandObserver,
    ) -> Result<Transition>;
    /// The minimum relaxed from `x` (made as `origin` says), refused unless
    /// it is one.
    fn minimum_at(&self, x: Vec<f64>, origin: String) -> Result<Endpoint>;
    /// The movable images of a segment's band.
    fn images(&self) -> usize;
}

/// The chain's model for an axisymmetric scene.
pub struct Axisymmetric<'a> {
    scene: &'a Scene,
    model: &'a Model,
    metric: Box<dyn Metric>,
}

impl<'a> Axisymmetric<'a> {
    pub fn new(scene: &'a Scene, model: &'a Model) -> Result<Self> {
        Ok(Axisymmetric {
            scene,
            model,
            metric: transition::metric(scene, model)?,
        })
    }
}

impl Segments for Axisymmetric<'_> {
    fn metric(&self) -> &dyn Metric {
        self.metric.as_ref()
    }

    fn band(
        &self,
        a: &Endpoint,
        b: &Endpoint,
        initial: Option<Vec<Vec<f64>>>,
        observer: &mut dyn BandObserver,
    ) -> Result<Transition> {
        transition::run(self.scene, self.model, a, b, initial, observer)
    }

    fn minimum_at(&self, x: Vec<f64>, origin: String) -> Result<Endpoint> {
        transition::endpoint_at(self.scene, self.model, x, origin, None::<Silent>)
    }

    fn images(&self) -> usize {
        self.scene.neb.images
    }
}

/// A transition path as a chain of bands.
#[derive(Clone)]
pub struct Chain {
    /// The minima in order along the path: the two endpoints first and last, the
    /// intermediate ones between.
    pub minima: Vec<Endpoint>,
    /// The band from `minima[i]` to `minima[i + 1]`, with its saddle.
    pub segments: Vec<Transition>,
    /// The segments joined into one band (shared minima once), with the highest
    /// saddle as its saddle: what the path file's `path`, `images` and `saddle`
    /// hold.
    pub whole: Transition,
    /// Iterations of the bands that met intermediate minima and were split (not
    /// counted in any segment).
    pub split_iterations: usize,
    /// Whether a band met more intermediate minima than [`MAX_SEGMENTS`] allowed
    /// (its segment still passes one).
    pub capped: bool,
    /// The softened stages the band was carried through before it ran at the
    /// scene's stretching ([`crate::jobs::stiffen`]); empty if there were none.
    pub stiffening: Vec<crate::jobs::stiffen_band::Stage>,
}

impl Chain {
    /// Band iterations in all: the softened stages', the split bands' and every
    /// segment's.
    pub fn iterations_in_all(&self) -> usize {
        self.stiffening.iter().map(|s| s.iterations).sum::<usize>()
            + self.split_iterations
            + self
                .segments
                .iter()
                .map(|t| t.band.iterations)
                .sum::<usize>()
    }

    /// The segment with the highest saddle (the last of equal energies).
    pub fn highest_segment(&self) -> Option<&Transition> {
        highest(&self.segments).map(|i| &self.segments[i])
    }

    /// Whether every segment's band converged.
    pub fn converged(&self) -> bool {
        self.segments.iter().all(|t| t.band.converged)
    }

    /// Whether every segment's saddle is first order.
    pub fn first_order(&self) -> bool {
        self.segments.iter().all(|t| t.saddle.is_first_order())
    }

    /// The index into `whole`'s images of each minimum.
    pub fn minimum_images(&self) -> Vec<usize> {
        let mut at = vec![0];
        for t in &self.segments {
            at.push(at[at.len() - 1] + t.band.images.len() - 1);
        }
        at
    }

    /// The index into `whole`'s images of each segment's saddle.
    pub fn saddle_images(&self) -> Vec<usize> {
        let starts = self.minimum_images();
        self.segments
            .iter()
            .zip(&starts)
            .map(|(t, s)| s + t.saddle.image)
            .collect()
    }
}

/// The chain through the minima `stops` in order: the band from each to the
/// next (from `bands[k]` where given, see [`transition::run`], or the
/// straight band where that one does not converge and the straight one
/// does), itself split at any intermediate minimum it meets, joined;
/// `observer` sees every band.
pub fn through(
    scene: &Scene,
    model: &Model,
    stops: &[Endpoint],
    bands: Vec<Option<Vec<Vec<f64>>>>,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    through_on(&Axisymmetric::new(scene, model)?, stops, bands, observer)
}

/// [`through`] on the model `segments_of` (axisymmetric or 2-D).
pub fn through_on(
    segments_of: &dyn Segments,
    stops: &[Endpoint],
    bands: Vec<Option<Vec<Vec<f64>>>>,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    let legs = stops.len().saturating_sub(1);
    let mut budget = MAX_SEGMENTS.saturating_sub(legs);
    let (mut split_iterations, mut capped) = (0, false);
    let mut minima = vec![stops[0].clone()];
    let mut segments = vec![];
    for (w, band) in stops.windows(2).zip(bands) {
        let given = band.is_some();
        let mut leg = |band| {
            relax(
                segments_of,
                &w[0],
                &w[1],
                band,
                observer,
                (&mut budget, &mut split_iterations, &mut capped),
            )
        };
        let (mut inner, mut parts) = leg(band)?;
        // a given band that does not converge again: the straight one instead
        // where that converges
        if given && !parts.iter().all(|t| t.band.converged) {
            let (straight_inner, straight) = leg(None)?;
            if straight.iter().all(|t| t.band.converged) {
                (inner, parts) = (straight_inner, straight);
            }
        }
        minima.extend(inner);
        minima.push(w[1].clone());
        segments.extend(parts);
    }
    split_iterations += without_loops(segments_of.metric(), &mut minima, &mut segments);
    let whole = join(segments_of.metric(), &segments);
    Ok(Chain {
        minima,
        segments,
        whole,
        split_iterations,
        capped,
        stiffening: vec![],
    })
}

/// Runs the band between `from` and `to` (from `initial` if given, see
/// [`transition::run`]) and splits it at every intermediate minimum it meets, as
/// the module says; `observer` sees every band.
pub fn run(
    scene: &Scene,
    model: &Model,
    from: &Endpoint,
    to: &Endpoint,
    initial: Option<Vec<Vec<f64>>>,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    run_on(
        &Axisymmetric::new(scene, model)?,
        from,
        to,
        initial,
        observer,
    )
}

/// [`run`] on the model `segments_of`.
pub fn run_on(
    segments_of: &dyn Segments,
    from: &Endpoint,
    to: &Endpoint,
    initial: Option<Vec<Vec<f64>>>,
    observer: &mut dyn BandObserver,
) -> Result<Chain> {
    let mut budget = MAX_SEGMENTS - 1;
    let (mut split_iterations, mut capped) = (0, false);
    let (inner, mut segments) = relax(
        segments_of,
        from,
        to,
        initial,
        observer,
        (&mut budget, &mut split_iterations, &mut capped),
    )?;
    let mut minima = vec![from.clone()];
    minima.extend(inner);
    minima.push(to.clone());
    split_iterations += without_loops(segments_of.metric(), &mut minima, &mut segments);
    let whole = join(segments_of.metric(), &segments);
    Ok(Chain {
        minima,
        segments,
        whole,
        split_iterations,
        capped,
        stiffening: vec![],
    })
}

/// The band from `a` to `b` split at its intermediate minima while `budget`
/// (splits still allowed) lasts: the intermediate minima in order and the bands
/// between. The iterations of split bands are added to `split_iterations`.
fn relax(
    segments_of: &dyn Segments,
    a: &Endpoint,
    b: &Endpoint,
    initial: Option<Vec<Vec<f64>>>,
    observer: &mut dyn BandObserver,
    (budget, split_iterations, capped): (&mut usize, &mut usize, &mut bool),
) -> Result<(Vec<Endpoint>, Vec<Transition>)> {
    let metric = segments_of.metric();
    let t = segments_of.band(a, b, initial, observer)?;
    // An unconverged band's dips need not lie on a minimum energy path: it is
    // not split.
    let mut found = if t.band.converged {
        intermediate_minima(segments_of, &t, a, b)
    } else {
        vec![]
    };
    if found.len() > *budget {
        *capped = true;
        found.truncate(*budget);
    }
    if found.is_empty() {
        return Ok((vec![], vec![t]));
    }
    *budget -= found.len();
    *split_iterations += t.band.iterations;
    let images = &t.band.images;
    let count = segments_of.images() + 2;
    let mut cuts: Vec<(usize, &Endpoint)> = vec![(0, a)];
    cuts.extend(found.iter().map(|(i, e)| (*i, e)));
    cuts.push((images.len() - 1, b));
    let (mut minima, mut segments) = (vec![], vec![]);
    for (k, w) in cuts.windows(2).enumerate() {
        let ((lo, left), (hi, right)) = (w[0], w[1]);
        let mut part = images[lo..=hi].to_vec();
        part[0] = left.relaxation.x.clone();
        let last = part.len() - 1;
        part[last] = right.relaxation.x.clone();
        let start = neb::resample(metric, &part, count);
        let (inner, bands) = relax(
            segments_of,
            left,
            right,
            Some(start),
            observer,
            (&mut *budget, &mut *split_iterations, &mut *capped),
        )?;
        minima.extend(inner);
        if k + 1 < cuts.len() - 1 {
            minima.push(right.clone());
        }
        segments.extend(bands);
    }
    Ok((minima, segments))
}

/// The minima the one band of `chain` met where it did not converge (stalled,
/// or stopped at its cap): its dips relaxed as [`intermediate_minima`] relaxes
/// a converged band's, in order along it; none for a chain of several
/// segments or a converged one. A stalled band's dips need not lie on a
/// minimum energy path, so the chain is not split there, but the minima they
/// relax to are minima of the landscape: the seeds of a network whose lowest
/// path may converge where the straight band did not.
pub fn stalled_minima(segments_of: &dyn Segments, chain: &Chain) -> Vec<Endpoint> {
    match (&chain.segments[..], &chain.minima[..]) {
        ([t], [a, b]) if !t.band.converged => intermediate_minima(segments_of, t, a, b)
            .into_iter()
            .map(|(_, m)| m)
            .collect(),
        _ => vec![],
    }
}

/// The interior images of `t`'s band (not its climbing image) whose energy is below
/// both neighbours' and which relax to a minimum farther than [`DISTINCT`] × the
/// band's arclength from `a`, `b` and each other: their indices and the minima, in
/// order along the band.
fn intermediate_minima(
    segments_of: &dyn Segments,
    t: &Transition,
    a: &Endpoint,
    b: &Endpoint,
) -> Vec<(usize, Endpoint)> {
    let (images, e) = (&t.band.images, &t.band.energies);
    let length = t.profile.s[t.profile.s.len() - 1];
    let mut known: Vec<Vec<f64>> = vec![a.relaxation.x.clone(), b.relaxation.x.clone()];
    let mut found = vec![];
    for i in 1..images.len() - 1 {
        if t.band.climbing == Some(i) || !(e[i] < e[i - 1] && e[i] < e[i + 1]) {
            continue;
        }
        let origin = format!("relaxed from an interior band image at E = {:.6}", e[i]);
        let Ok(minimum) = segments_of.minimum_at(images[i].clone(), origin) else {
            continue;
        };
        let x = &minimum.relaxation.x;
        let distinct = known
            .iter()
            .all(|y| minimum.distance_to(segments_of.metric(), y) > DISTINCT * length);
        if distinct {
            known.push(x.clone());
            found.push((i, minimum));
        }
    }
    found
}

/// Cuts the loops out of a chain ([`cut_loops`]): a minimum that recurs
/// further along it is the same point to [`DISTINCT`] × the whole chain's
/// arclength in `metric` (a band split at an intermediate minimum can meet
/// one that an earlier part of the chain already passes). Returns the band
/// iterations of the segments left out.
fn without_loops(
    metric: &dyn Metric,
    minima: &mut Vec<Endpoint>,
    segments: &mut Vec<Transition>,
) -> usize {
    let length: f64 = segments
        .iter()
        .map(|t| t.profile.s[t.profile.s.len() - 1])
        .sum();
    let same =
        |a: &Endpoint, b: &Endpoint| a.distance_to(metric, &b.relaxation.x) <= DISTINCT * length;
    cut_loops(minima, segments, same)
        .iter()
        .map(|t| t.band.iterations)
        .sum()
}

/// Where a minimum of the chain `minima` (joined by `segments`, segment `k`
/// from minimum `k` to `k + 1`) recurs further along it (`same`), the
/// segments between its first and its last occurrence are left out and one
/// occurrence stays: the first, or the chain's end where it recurs there (so
/// that the ends keep their origins); from the start of the chain on.
/// Returns the segments left out.
fn cut_loops<M, S>(
    minima: &mut Vec<M>,
    segments: &mut Vec<S>,
    same: impl Fn(&M, &M) -> bool,
) -> Vec<S> {
    let mut dropped = vec![];
    let mut i = 0;
    while i < minima.len() {
        let last = (i + 1..minima.len())
            .rev()
            .find(|&j| same(&minima[i], &minima[j]));
        if let Some(j) = last {
            dropped.extend(segments.drain(i..j));
            if j == minima.len() - 1 {
                minima.drain(i..j);
            } else {
                minima.drain(i + 1..=j);
            }
        }
        i += 1;
    }
    dropped
}

/// The index of the segment with the highest saddle (the last of equal
/// energies); `None` where there is none.
fn highest(segments: &[Transition]) -> Option<usize> {
    (0..segments.len()).max_by(|&i, &j| {
        segments[i]
            .saddle
            .energy
            .total_cmp(&segments[j].saddle.energy)
    })
}

/// The segments joined into one band and analysed as one: images, energies,
/// gradients and forces concatenated (each shared minimum once), histories one
/// after the other, the profile over the whole, and the highest segment's saddle
/// (its refinement, and the barriers from it to the two ends).
fn join(metric: &dyn Metric, segments: &[Transition]) -> Transition {
    if segments.len() == 1 {
        return segments[0].clone();
    }
    let mut band = Band {
        images: vec![],
        energies: vec![],
        gradients: vec![],
        tangential: vec![],
        perpendicular: vec![],
        climbing: None,
        converged: segments.iter().all(|t| t.band.converged),
        iterations: segments.iter().map(|t| t.band.iterations).sum(),
        reason: if segments.iter().all(|t| t.band.converged) {
            format!("converged in all {} segments", segments.len())
        } else {
            segments
                .iter()
                .enumerate()
                .filter(|(_, t)| !t.band.converged)
                .map(|(k, t)| format!("segment {k}: {}", t.band.reason))
                .collect::<Vec<_>>()
                .join("; ")
        },
        history: vec![],
    };
    #[allow(
        clippy::expect_used,
        reason = "a chain has at least one segment (its band)"
    )]
    let highest = highest(segments).expect("one segment");
    let (mut offset, mut start) = (0, 0);
    for (k, t) in segments.iter().enumerate() {
        let b = &t.band;
        let skip = usize::from(k > 0);
        band.images.extend(b.images[skip..].iter().cloned());
        band.energies.extend(&b.energies[skip..]);
        band.gradients.extend(b.gradients[skip..].iter().cloned());
        band.tangential.extend(&b.tangential[skip..]);
        band.perpendicular.extend(&b.perpendicular[skip..]);
        if k == highest {
            band.climbing = b.climbing.map(|c| offset + c);
            start = offset;
        }
        let (it0, s0) = band
            .history
            .last()
            .map_or((0, 0.0), |r: &HistoryRow| (r.iteration + 1, r.seconds));
        band.history.extend(b.history.iter().map(|r| HistoryRow {
            iteration: it0 + r.iteration,
            seconds: s0 + r.seconds,
            ..*r
        }));
        offset += b.images.len() - 1;
    }
    let top = &segments[highest];
    let mut saddle = top.saddle.clone();
    saddle.image += start;
    let mut whole_profile = profile(metric, &band.images, &band.energies, &band.gradients);
    whole_profile.set_saddle(saddle.image, saddle.energy);
    Transition {
        band,
        profile: whole_profile,
        saddle,
        saddle_force: top.saddle_force,
        refinement: top.refinement.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::cut_loops;

    /// A chain of labelled minima (equal labels: the same point) and its
    /// segments `(from, to)` by position, cut.
    /// A segment by the positions of the minima it joins.
    type Segment = (usize, usize);

    fn cut(labels: &[u8]) -> (Vec<u8>, Vec<Segment>, Vec<Segment>) {
        let mut minima = labels.to_vec();
        let mut segments: Vec<Segment> = (0..labels.len() - 1).map(|k| (k, k + 1)).collect();
        let dropped = cut_loops(&mut minima, &mut segments, |a, b| a == b);
        (minima, segments, dropped)
    }

    #[test]
    fn a_chain_without_recurring_minima_is_kept() {
        let (minima, segments, dropped) = cut(&[0, 1, 2, 3]);
        assert_eq!(minima, vec![0, 1, 2, 3]);
        assert_eq!(segments, vec![(0, 1), (1, 2), (2, 3)]);
        assert!(dropped.is_empty());
    }

    /// `0 → A → B → C → D → A → B → A → D → C → 9` (the shape of a chain the
    /// 2-D band of configs/surface/bent.toml met): the first `A` is joined by
    /// the segment after its last occurrence, then `D`'s loop is cut the same
    /// way; what stays is a chain from each kept minimum on by the segment
    /// that leaves its last occurrence.
    #[test]
    fn recurring_minima_are_cut_from_their_first_to_their_last_occurrence() {
        let labels = [0, 1, 2, 3, 4, 1, 2, 1, 4, 3, 9];
        let (minima, segments, dropped) = cut(&labels);
        assert_eq!(minima, vec![0, 1, 4, 3, 9]);
        assert_eq!(segments, vec![(0, 1), (7, 8), (8, 9), (9, 10)]);
        assert_eq!(dropped.len(), 6);
        for (k, (from, to)) in segments.iter().enumerate() {
            // each segment joins the kept minima it stands between
            assert_eq!((labels[*from], labels[*to]), (minima[k], minima[k + 1]));
        }
    }

    /// Where the end recurs inside the chain, the end stays (its origin) and
    /// the chain reaches it by the segment into its first occurrence.
    #[test]
    fn a_recurring_end_stays_the_end() {
        let (minima, segments, _) = cut(&[0, 1, 5, 2, 5]);
        assert_eq!(minima, vec![0, 1, 5]);
        assert_eq!(segments, vec![(0, 1), (1, 2)]);
    }
}
