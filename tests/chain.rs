//! Paths through intermediate minima: at the thesis's T = 100 set the band from
//! the minimum of `twist:0.8` to that of `twist:8` dips through a third minimum
//! (which no twist guess reaches); the job splits it there into a chain of two
//! bands.

mod common;

use common::Quiet;
use pellicle::jobs::chain;
use pellicle::jobs::guess::Guess;
use pellicle::jobs::transition::{self, Endpoint};
use pellicle::model::Model;
use pellicle::numerics::Silent;

/// The metric distance between two shapes.
fn distance(metric: &dyn pellicle::numerics::metric::Metric, a: &Endpoint, b: &Endpoint) -> f64 {
    a.distance_to(metric, &b.relaxation.x)
}

#[test]
fn a_band_through_an_intermediate_minimum_becomes_a_chain_of_verified_saddles() {
    let sc = common::config("chiral-1-1-100-chain");
    let model = Model::new(&sc);
    let metric = transition::metric(&sc, &model).unwrap();
    let end = |g: &str| {
        transition::endpoint(&sc, &model, &g.parse::<Guess>().unwrap(), None::<Quiet>).unwrap()
    };
    let (a, b) = (end("twist:0.8"), end("twist:8"));
    assert!(distance(metric.as_ref(), &a, &b) > 1e-2);
    let mut saddles_each_way = vec![];
    let mut first_middle: Option<Endpoint> = None;
    for (from, to) in [(&a, &b), (&b, &a)] {
        let ch = chain::run(&sc, &model, from, to, None, &mut Silent).unwrap();
        assert_eq!(ch.segments.len(), 2, "{}", ch.whole.band.reason);
        assert!(ch.converged() && ch.first_order());
        // the intermediate minimum is a minimum distinct from both ends, below both
        // saddles beside it, and the same both ways round
        let mid = &ch.minima[1];
        assert!(mid.relaxation.is_minimum());
        assert!(
            distance(metric.as_ref(), mid, &a) > 1e-2 && distance(metric.as_ref(), mid, &b) > 1e-2
        );
        assert!(ch
            .segments
            .iter()
            .all(|t| t.saddle.energy > mid.relaxation.energy));
        if let Some(first) = &first_middle {
            assert!(distance(metric.as_ref(), mid, first) < 1e-6);
        }
        first_middle.get_or_insert_with(|| mid.clone());
        // every saddle refined, first order, and the saddle of a band run directly
        // between the same two minima
        for (k, seg) in ch.segments.iter().enumerate() {
            let r = seg.refinement.as_ref().expect("refined");
            assert!(r.stop.succeeded(), "segment {k}: {}", r.stop);
            assert!(seg.saddle.is_first_order());
            assert!(seg.band.iterations <= 500);
            // images on both sides of the climbing image
            let c = seg.band.climbing.expect("a climbing image");
            assert!(
                c >= 2 && c + 3 <= seg.band.images.len(),
                "segment {k}: climbing image {c}"
            );
            let direct = transition::run(
                &sc,
                &model,
                &ch.minima[k],
                &ch.minima[k + 1],
                None,
                &mut Silent,
            )
            .unwrap();
            assert!(direct.band.converged && direct.saddle.is_first_order());
            let rel = (seg.saddle.energy - direct.saddle.energy).abs() / direct.saddle.energy;
            assert!(
                rel < 1e-8,
                "segment {k}: {} vs {}",
                seg.saddle.energy,
                direct.saddle.energy
            );
        }
        // the joined band: minima and saddles where the chain says, barrier from
        // the highest saddle
        let w = &ch.whole;
        let (mins, sads) = (ch.minimum_images(), ch.saddle_images());
        assert_eq!(mins[2], w.band.images.len() - 1);
        for (k, m) in ch.minima.iter().enumerate() {
            assert_eq!(w.band.images[mins[k]], m.relaxation.x);
        }
        let top = ch
            .segments
            .iter()
            .map(|t| t.saddle.energy)
            .fold(f64::MIN, f64::max);
        assert_eq!(w.saddle.energy, top);
        assert!(sads.contains(&w.saddle.image));
        assert!((w.profile.forward_barrier - (top - from.relaxation.energy)).abs() < 1e-12);
        assert!((w.profile.backward_barrier - (top - to.relaxation.energy)).abs() < 1e-12);
        saddles_each_way.push(
            ch.segments
                .iter()
                .map(|t| t.saddle.energy)
                .collect::<Vec<_>>(),
        );
    }
    // the same chain both ways round
    let (there, back) = (&saddles_each_way[0], &saddles_each_way[1]);
    for (x, y) in there.iter().zip(back.iter().rev()) {
        assert!((x - y).abs() < 1e-8 * x.abs(), "{there:?} vs {back:?}");
    }
}

#[test]
fn a_band_without_intermediate_minima_stays_one_segment() {
    let sc = common::config("reduced-switch");
    let model = Model::new(&sc);
    let end = |g: &str| {
        transition::endpoint(&sc, &model, &g.parse::<Guess>().unwrap(), None::<Quiet>).unwrap()
    };
    let (a, b) = (end("twist:1.0"), end("twist:-1.0"));
    let ch = chain::run(&sc, &model, &a, &b, None, &mut Silent).unwrap();
    assert_eq!(ch.segments.len(), 1);
    assert_eq!(ch.minima.len(), 2);
    assert_eq!(ch.split_iterations, 0);
    assert_eq!(ch.minimum_images(), vec![0, ch.whole.band.images.len() - 1]);
    assert_eq!(ch.whole.saddle.energy, ch.segments[0].saddle.energy);
}

/// The scenes whose converged single band passes intermediate minima (B2 = 100,
/// T = 1e4) become chains: every segment converged within 500
/// iterations to a refined first-order saddle, and the chain the same both ways
/// round (saddle energies reversed, to 1e-8 relative), so both barriers agree.
#[test]
fn thesis_and_stress_scenes_with_intermediate_minima_give_the_same_chain_both_ways() {
    for name in ["chiral-1-100-1", "stress/stiff-t1e4"] {
        let sc = common::config(name);
        let model = Model::new(&sc);
        let end = |g: &Option<String>| {
            let g: Guess = g.as_deref().unwrap().parse().unwrap();
            transition::endpoint(&sc, &model, &g, None::<Quiet>).unwrap()
        };
        let (a, b) = (end(&sc.neb.from), end(&sc.neb.to));
        let chains = [
            chain::run(&sc, &model, &a, &b, None, &mut Silent).unwrap(),
            chain::run(&sc, &model, &b, &a, None, &mut Silent).unwrap(),
        ];
        for ch in &chains {
            assert!(ch.segments.len() > 1 && !ch.capped, "{name}");
            for (k, seg) in ch.segments.iter().enumerate() {
                assert!(
                    seg.band.converged,
                    "{name} segment {k}: {}",
                    seg.band.reason
                );
                assert!(seg.band.iterations <= 500, "{name} segment {k}");
                assert!(seg.saddle.is_first_order(), "{name} segment {k}");
                let r = seg.refinement.as_ref().expect("refined");
                assert!(r.stop.succeeded(), "{name} segment {k}: {}", r.stop);
            }
            println!(
                "{name}: {} segments, saddles {:?}, barrier {:.10}",
                ch.segments.len(),
                ch.segments
                    .iter()
                    .map(|t| t.saddle.energy)
                    .collect::<Vec<_>>(),
                ch.whole.profile.forward_barrier
            );
        }
        let saddles = |c: &chain::Chain| {
            c.segments
                .iter()
                .map(|t| t.saddle.energy)
                .collect::<Vec<_>>()
        };
        let (there, mut back) = (saddles(&chains[0]), saddles(&chains[1]));
        back.reverse();
        assert_eq!(there.len(), back.len(), "{name}");
        let barrier = chains[0].whole.profile.forward_barrier;
        for (x, y) in there.iter().zip(&back) {
            assert!(
                (x - y).abs() <= 1e-8 * barrier.max(1.0),
                "{name}: {there:?} vs {back:?}"
            );
        }
    }
}
