//! Quality chosen from measurements: every technique's quality knobs as data, the Pareto front
//! of time against error, the choosers (`max error`, `time budget`), the combination of
//! per-technique fronts by marginal error per millisecond, and the run-time controller that steps
//! along a front when the frame leaves its budget.
//!
//! Nothing here renders: a calibrator (the samples' `--quality auto`) builds configurations from
//! [`Knob`]s, times and scores them, and hands the [`Point`]s to these functions.
//!
//! A technique declares its knobs once, next to its settings (`view::SHADOW_QUALITY`,
//! `passes::ibl::QUALITY`, ...), and adds one line to [`TECHNIQUES`].
#![forbid(unsafe_code)]

use std::fmt::Write as _;

pub use crate::knobs::{Knob, Technique};

/// Every technique's knobs: one entry per technique, declared in its own module.
pub const TECHNIQUES: &[&Technique] = &[
    &crate::view::SHADOW_QUALITY,
    &crate::view::CASCADE_QUALITY,
    &crate::scene::PARALLAX_QUALITY,
    &crate::view::PROBE_QUALITY,
    &crate::passes::ibl::QUALITY,
    &crate::view::MSAA_QUALITY,
    &crate::effects::QUALITY,
];

/// The knob of `flag`, searched in every technique.
pub fn knob(flag: &str) -> Option<(&'static Technique, &'static Knob)> {
    TECHNIQUES
        .iter()
        .flat_map(|t| t.knobs.iter().map(move |k| (*t, k)))
        .find(|(_, k)| k.flag == flag)
}

/// A fixed setting per knob for users who do not calibrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preset {
    /// Every knob at its cheapest value.
    Low,
    /// Every knob at the middle of its values.
    Medium,
    /// Every knob at its reference.
    High,
}

impl Preset {
    /// The preset's value of `knob`.
    pub fn value(self, knob: &Knob) -> &'static str {
        match self {
            Preset::Low => knob.values[0],
            Preset::Medium => knob.values[knob.values.len() / 2],
            Preset::High => knob.reference,
        }
    }
}

/// A configuration: one value per calibrated knob, as (flag, value) pairs.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct Config(pub Vec<(String, String)>);

impl Config {
    /// The value of `flag`, if the configuration sets it.
    pub fn get(&self, flag: &str) -> Option<&str> {
        self.0.iter().find(|(f, _)| f == flag).map(|(_, v)| v.as_str())
    }

    /// Sets `flag` to `value` (replacing its value when present).
    pub fn set(&mut self, flag: &str, value: &str) {
        match self.0.iter_mut().find(|(f, _)| f == flag) {
            Some(p) => p.1 = value.to_string(),
            None => self.0.push((flag.to_string(), value.to_string())),
        }
    }

    /// The command-line arguments that reproduce it (`["--shadow-size", "1024", ...]`).
    pub fn args(&self) -> Vec<String> {
        self.0
            .iter()
            .flat_map(|(f, v)| [format!("--{f}"), v.clone()])
            .collect()
    }

    /// The arguments as one line (`--shadow-size 1024 --filter pcf3`).
    pub fn flags(&self) -> String {
        self.args().join(" ")
    }

    /// The sum of its values' nominal cost ranks (knobs not in the registry rank 0): the
    /// tie-break between configurations whose measured times are within the noise.
    pub fn rank(&self) -> usize {
        self.0
            .iter()
            .map(|(f, v)| knob(f).map_or(0, |(_, k)| k.rank(v)))
            .sum()
    }

    /// Parses [`Config::flags`]' format back.
    pub fn parse(s: &str) -> Option<Config> {
        let words: Vec<&str> = s.split_whitespace().collect();
        if words.len() % 2 != 0 {
            return None;
        }
        let mut c = Config::default();
        for pair in words.chunks_exact(2) {
            c.set(pair[0].strip_prefix("--")?, pair[1]);
        }
        Some(c)
    }
}

/// A measured configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The configuration.
    pub config: Config,
    /// Its frame time in milliseconds (the calibrator's statistic: GPU time, median of frames,
    /// mean over views).
    pub ms: f64,
    /// Its error against the reference (the calibrator's metric: mean FLIP, worst view).
    pub error: f64,
}

/// Whether `a` dominates `b`: no slower, no worse, and better in one of the two.
pub fn dominates(a: &Point, b: &Point) -> bool {
    a.ms <= b.ms && a.error <= b.error && (a.ms < b.ms || a.error < b.error)
}

/// The non-dominated points of `points`, by time ascending (so by error descending). Of equal
/// points (same time and error) the lowest-ranked configuration stays. NaN times or errors are
/// left out.
pub fn pareto_front(points: &[Point]) -> Vec<Point> {
    let mut v: Vec<&Point> = points
        .iter()
        .filter(|p| p.ms.is_finite() && p.error.is_finite())
        .collect();
    v.sort_by(|a, b| {
        a.ms.total_cmp(&b.ms)
            .then(a.error.total_cmp(&b.error))
            .then(a.config.rank().cmp(&b.config.rank()))
    });
    let mut front: Vec<Point> = Vec::new();
    for p in v {
        // Sorted by time: p is dominated iff a kept point has no more error.
        let dominated = front.iter().any(|q| q.error <= p.error);
        if !dominated {
            front.push(p.clone());
        }
    }
    front
}

/// The points no other point beats on every knob's nominal cost rank and on error (a partial
/// order that never reads the timings, so the set is the same from run to run however noisy the
/// clock): a search's candidates for combination when its timings cannot be trusted to order
/// near neighbours. Sorted by error ascending.
pub fn rank_front(points: &[Point]) -> Vec<Point> {
    let ranks = |c: &Config| -> Vec<(String, usize)> {
        c.0.iter()
            .map(|(f, v)| (f.clone(), knob(f).map_or(0, |(_, k)| k.rank(v))))
            .collect()
    };
    let beats = |a: &Point, b: &Point| {
        let (ra, rb) = (ranks(&a.config), ranks(&b.config));
        let no_dearer = rb
            .iter()
            .all(|(f, r)| ra.iter().find(|(g, _)| g == f).is_none_or(|(_, s)| s <= r));
        let cheaper = rb
            .iter()
            .any(|(f, r)| ra.iter().find(|(g, _)| g == f).is_some_and(|(_, s)| s < r));
        no_dearer && a.error <= b.error && (cheaper || a.error < b.error)
    };
    let ok: Vec<&Point> = points.iter().filter(|p| p.error.is_finite()).collect();
    let mut v: Vec<Point> = ok
        .iter()
        .filter(|p| !ok.iter().any(|q| beats(q, p)))
        .map(|p| (*p).clone())
        .collect();
    v.sort_by(|a, b| {
        a.error
            .total_cmp(&b.error)
            .then(a.config.rank().cmp(&b.config.rank()))
    });
    v
}

/// Every combination of one point per front (the union of their configurations), or None when
/// there are more than `limit`.
pub fn combinations(fronts: &[Vec<Point>], limit: usize) -> Option<Vec<Config>> {
    let n = fronts
        .iter()
        .try_fold(1usize, |n, f| n.checked_mul(f.len().max(1)))?;
    if n > limit {
        return None;
    }
    let mut out = vec![Config::default()];
    for f in fronts.iter().filter(|f| !f.is_empty()) {
        out = out
            .iter()
            .flat_map(|c| {
                f.iter().map(move |p| {
                    let mut c = c.clone();
                    for (flag, v) in &p.config.0 {
                        c.set(flag, v);
                    }
                    c
                })
            })
            .collect();
    }
    Some(out)
}

/// The cheapest point of `points` whose error is at most `max_error`. Points within `noise`
/// (a fraction, e.g. 0.05) of the fastest such point count as equally fast, and of those the
/// lowest-ranked configuration wins (then the lower error): timing noise cannot flip the choice
/// between two configurations that close.
pub fn cheapest_within(points: &[Point], max_error: f64, noise: f64) -> Option<&Point> {
    let ok: Vec<&Point> = points
        .iter()
        .filter(|p| p.error <= max_error && p.ms.is_finite())
        .collect();
    let fastest = ok.iter().map(|p| p.ms).min_by(f64::total_cmp)?;
    ok.into_iter()
        .filter(|p| p.ms <= fastest * (1.0 + noise))
        .min_by(|a, b| {
            a.config
                .rank()
                .cmp(&b.config.rank())
                .then(a.error.total_cmp(&b.error))
        })
}

/// The point of least error whose time is at most `budget_ms`. Points whose errors are within
/// `noise` (relative, plus 1e-6 absolute) of the least count as equally good, and of those the
/// fastest wins.
pub fn best_within(points: &[Point], budget_ms: f64, noise: f64) -> Option<&Point> {
    let ok: Vec<&Point> = points
        .iter()
        .filter(|p| p.ms <= budget_ms && p.error.is_finite())
        .collect();
    let least = ok.iter().map(|p| p.error).min_by(f64::total_cmp)?;
    ok.into_iter()
        .filter(|p| p.error <= least * (1.0 + noise) + 1e-6)
        .min_by(|a, b| a.ms.total_cmp(&b.ms))
}

/// The configurations along which per-technique fronts combine: from every technique at its
/// front's least-error point, one technique at a time steps to its next cheaper point, the step
/// that saves the most milliseconds per unit of error added first (errors and savings assumed
/// additive: what the calibrator then measures). `fronts[i]` is technique i's front (by time
/// ascending, as [`pareto_front`] returns it); the path's first configuration is the union of
/// the least-error points, its last the union of the cheapest.
pub fn combine(fronts: &[Vec<Point>]) -> Vec<Config> {
    let mut at: Vec<usize> = fronts.iter().map(|f| f.len().saturating_sub(1)).collect();
    let union = |at: &[usize]| {
        let mut c = Config::default();
        for (f, &i) in fronts.iter().zip(at) {
            if let Some(p) = f.get(i) {
                for (flag, v) in &p.config.0 {
                    c.set(flag, v);
                }
            }
        }
        c
    };
    let mut path = vec![union(&at)];
    loop {
        let mut best: Option<(f64, usize)> = None;
        for (t, f) in fronts.iter().enumerate() {
            if at[t] == 0 {
                continue;
            }
            let (cur, next) = (&f[at[t]], &f[at[t] - 1]);
            let saved = cur.ms - next.ms;
            let added = (next.error - cur.error).max(1e-9);
            let ratio = saved / added;
            if best.is_none_or(|(r, _)| ratio > r) {
                best = Some((ratio, t));
            }
        }
        let Some((_, t)) = best else { break };
        at[t] -= 1;
        path.push(union(&at));
    }
    path
}

/// The front as CSV: `ms,error,flags`, one point per line.
pub fn front_csv(front: &[Point]) -> String {
    let mut s = String::from("ms,error,flags\n");
    for p in front {
        let _ = writeln!(s, "{:.4},{:.6},{}", p.ms, p.error, p.config.flags());
    }
    s
}

/// Reads [`front_csv`]'s format back (None when a line does not parse).
pub fn parse_front_csv(text: &str) -> Option<Vec<Point>> {
    let mut lines = text.lines();
    if lines.next()? != "ms,error,flags" {
        return None;
    }
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let mut f = l.splitn(3, ',');
            let ms = f.next()?.parse().ok()?;
            let error = f.next()?.parse().ok()?;
            let config = Config::parse(f.next()?)?;
            Some(Point { config, ms, error })
        })
        .collect()
}

/// The front as JSON: an array of `{"ms", "error", "flags"}` objects.
pub fn front_json(front: &[Point]) -> String {
    let items: Vec<String> = front
        .iter()
        .map(|p| {
            format!(
                "{{\"ms\":{:.4},\"error\":{:.6},\"flags\":{:?}}}",
                p.ms,
                p.error,
                p.config.flags()
            )
        })
        .collect();
    format!("[\n  {}\n]\n", items.join(",\n  "))
}

/// A 64-bit FNV-1a hash (the quality cache's key: stable across builds and platforms, unlike
/// the standard library's hasher).
pub fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    // FNV-1a, 64-bit offset basis and prime (Fowler, Noll, Vo).
    let mut h = seed ^ 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The run-time side of `--budget-ms`: steps along a front (by time ascending) when the
/// measured frame time leaves the budget for long enough.
///
/// - It steps down (cheaper) when the median of the last frames stayed over the budget for
///   `hold_s` seconds; up (dearer) when the next dearer point, its calibrated time scaled by the
///   ratio of measured to calibrated time at the current point, fits under `headroom` × the
///   budget for `hold_s` seconds.
/// - At most one switch per `min_interval_s`.
/// - It never returns to a point it left for being over budget unless the frame got at least
///   `headroom` cheaper than it was then (the load changed): a constant load settles and stays.
#[derive(Debug, Clone)]
pub struct Controller {
    front: Vec<f64>,
    at: usize,
    budget_ms: f64,
    recent: std::collections::VecDeque<f64>,
    over_since: Option<f64>,
    under_since: Option<f64>,
    last_switch: Option<f64>,
    /// Per point, the measured-to-calibrated ratio at which it was left for being over budget.
    left_over_at: Vec<Option<f64>>,
    /// Frames in the running median.
    pub window: usize,
    /// Seconds out of budget before a switch.
    pub hold_s: f64,
    /// The least time between two switches.
    pub min_interval_s: f64,
    /// The fraction of the budget a step up must fit under.
    pub headroom: f64,
}

impl Controller {
    /// A controller over the calibrated times `front_ms` (ascending), starting at point `start`.
    pub fn new(front_ms: Vec<f64>, start: usize, budget_ms: f64) -> Self {
        let n = front_ms.len();
        Self {
            front: front_ms,
            at: start.min(n.saturating_sub(1)),
            budget_ms,
            recent: Default::default(),
            over_since: None,
            under_since: None,
            last_switch: None,
            left_over_at: vec![None; n],
            window: 15,
            hold_s: 0.5,
            min_interval_s: 2.0,
            headroom: 0.9,
        }
    }

    /// The current point's index.
    pub fn current(&self) -> usize {
        self.at
    }

    /// Takes a frame's measured time at `now_s`; returns the new point's index when it switches.
    pub fn observe(&mut self, frame_ms: f64, now_s: f64) -> Option<usize> {
        if !frame_ms.is_finite() || self.front.is_empty() {
            return None;
        }
        self.recent.push_back(frame_ms);
        while self.recent.len() > self.window {
            self.recent.pop_front();
        }
        if self.recent.len() < self.window.min(5) {
            return None;
        }
        let mut s: Vec<f64> = self.recent.iter().copied().collect();
        s.sort_by(f64::total_cmp);
        let median = s[s.len() / 2];
        let calibrated = self.front[self.at].max(1e-6);
        let ratio = median / calibrated;
        let over = median > self.budget_ms && self.at > 0;
        let up_fits = self.at + 1 < self.front.len() && {
            let predicted = self.front[self.at + 1] * ratio;
            let fits = predicted <= self.headroom * self.budget_ms;
            // A point left for being over budget needs the load to have dropped since.
            let recovered = self.left_over_at[self.at + 1].is_none_or(|r| ratio <= self.headroom * r);
            fits && recovered
        };
        self.over_since = if over {
            self.over_since.or(Some(now_s))
        } else {
            None
        };
        self.under_since = if up_fits {
            self.under_since.or(Some(now_s))
        } else {
            None
        };
        let may_switch = self.last_switch.is_none_or(|t| now_s - t >= self.min_interval_s);
        if !may_switch {
            return None;
        }
        let held = |since: Option<f64>| since.is_some_and(|t| now_s - t >= self.hold_s);
        let next = if held(self.over_since) {
            self.left_over_at[self.at] = Some(ratio);
            self.at - 1
        } else if held(self.under_since) {
            self.at + 1
        } else {
            return None;
        };
        self.at = next;
        self.last_switch = Some(now_s);
        self.over_since = None;
        self.under_since = None;
        self.recent.clear();
        Some(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(ms: f64, error: f64, flags: &str) -> Point {
        Point {
            config: Config::parse(flags).unwrap(),
            ms,
            error,
        }
    }

    #[test]
    fn every_knob_is_well_formed_and_named_once() {
        let mut flags = Vec::new();
        for t in TECHNIQUES {
            assert!(!t.knobs.is_empty(), "{}: no knobs", t.name);
            for k in t.knobs {
                assert!(!k.values.is_empty(), "--{}: no values", k.flag);
                assert!(!flags.contains(&k.flag), "--{} declared twice", k.flag);
                flags.push(k.flag);
            }
        }
    }

    #[test]
    fn the_front_keeps_exactly_the_non_dominated_points() {
        // A deterministic cloud of points (a linear congruential sequence).
        let mut x: u64 = 12345;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64
        };
        let points: Vec<Point> = (0..200)
            .map(|i| {
                p(
                    (next() * 20.0).round() / 2.0,
                    (next() * 10.0).round() / 10.0,
                    &format!("--shadow-size {i}"),
                )
            })
            .collect();
        let front = pareto_front(&points);
        assert!(!front.is_empty());
        for f in &front {
            assert!(
                !points.iter().any(|q| dominates(q, f)),
                "a front point is dominated"
            );
        }
        for q in &points {
            let on = front.iter().any(|f| f.ms == q.ms && f.error == q.error);
            let dominated = points.iter().any(|r| dominates(r, q));
            assert!(on || dominated, "a non-dominated point is missing");
        }
        assert!(front
            .windows(2)
            .all(|w| w[0].ms < w[1].ms && w[0].error > w[1].error));
    }

    #[test]
    fn combinations_take_one_point_per_front() {
        let a = vec![
            p(1.0, 0.3, "--shadow-size 256"),
            p(2.0, 0.1, "--shadow-size 1024"),
        ];
        let b = vec![
            p(0.0, 0.0, "--steps 4"),
            p(0.0, 0.0, "--steps 8"),
            p(0.0, 0.0, "--steps 16"),
        ];
        let combos = combinations(&[a.clone(), b], 100).unwrap();
        assert_eq!(combos.len(), 6);
        assert!(combos.contains(&Config::parse("--shadow-size 1024 --steps 8").unwrap()));
        assert!(combinations(&[a.clone(), a], 3).is_none());
    }

    #[test]
    fn the_rank_front_ignores_the_clock() {
        let pts = [
            p(9.0, 0.30, "--shadow-size 256 --filter nearest"),
            p(1.0, 0.30, "--shadow-size 512 --filter nearest"),
            p(5.0, 0.10, "--shadow-size 512 --filter hw"),
            p(2.0, 0.20, "--shadow-size 1024 --filter hw"),
        ];
        let f = rank_front(&pts);
        let flags: Vec<String> = f.iter().map(|p| p.config.flags()).collect();
        // 512/nearest has no less error than 256/nearest at a dearer size; 1024/hw has more
        // error than 512/hw at a dearer size: both go, whatever their times.
        assert_eq!(
            flags,
            [
                "--shadow-size 512 --filter hw",
                "--shadow-size 256 --filter nearest"
            ]
        );
    }

    #[test]
    fn nan_points_never_enter_the_front() {
        let front = pareto_front(&[p(f64::NAN, 0.0, ""), p(1.0, f64::NAN, ""), p(2.0, 1.0, "")]);
        assert_eq!(front.len(), 1);
        assert_eq!(front[0].ms, 2.0);
    }

    #[test]
    fn choosers_pick_the_cheapest_within_error_and_the_best_within_time() {
        let pts = [
            p(1.0, 0.30, "--shadow-size 256"),
            p(2.0, 0.10, "--shadow-size 512"),
            p(4.0, 0.05, "--shadow-size 1024"),
            p(8.0, 0.01, "--shadow-size 2048"),
        ];
        assert_eq!(cheapest_within(&pts, 0.06, 0.0).unwrap().ms, 4.0);
        assert_eq!(cheapest_within(&pts, 0.5, 0.0).unwrap().ms, 1.0);
        assert!(cheapest_within(&pts, 0.001, 0.0).is_none());
        assert_eq!(best_within(&pts, 5.0, 0.0).unwrap().ms, 4.0);
        assert!(best_within(&pts, 0.5, 0.0).is_none());
        // Within the noise the lower-ranked configuration wins, whichever measured faster.
        let close = [
            p(4.1, 0.0, "--shadow-size 1024"),
            p(4.0, 0.0, "--shadow-size 2048"),
        ];
        assert_eq!(
            cheapest_within(&close, 0.1, 0.05)
                .unwrap()
                .config
                .get("shadow-size"),
            Some("1024")
        );
        assert_eq!(
            cheapest_within(&close, 0.1, 0.0)
                .unwrap()
                .config
                .get("shadow-size"),
            Some("2048")
        );
    }

    #[test]
    fn combining_fronts_walks_from_best_to_cheapest_by_marginal_gain() {
        let a = vec![
            p(1.0, 0.2, "--shadow-size 512"),
            p(5.0, 0.0, "--shadow-size 2048"),
        ];
        let b = vec![
            p(1.0, 0.5, "--steps 4"),
            p(2.0, 0.01, "--steps 16"),
            p(3.0, 0.0, "--steps 64"),
        ];
        let path = combine(&[a, b]);
        let flags: Vec<String> = path.iter().map(Config::flags).collect();
        assert_eq!(
            flags,
            [
                "--shadow-size 2048 --steps 64",
                // steps 64 -> 16 saves 1 ms for 0.01 (100/unit); size 2048 -> 512 saves 4 for 0.2 (20).
                "--shadow-size 2048 --steps 16",
                "--shadow-size 512 --steps 16",
                "--shadow-size 512 --steps 4",
            ]
        );
    }

    #[test]
    fn config_flags_and_csv_round_trip() {
        let front = vec![
            p(1.5, 0.25, "--shadow-size 512 --filter pcf3"),
            p(3.0, 0.0, "--shadow-size 4096 --filter hw"),
        ];
        assert_eq!(front[0].config.flags(), "--shadow-size 512 --filter pcf3");
        let back = parse_front_csv(&front_csv(&front)).unwrap();
        assert_eq!(back, front);
        assert!(parse_front_csv("ms,error,flags\n1,2,--odd").is_none());
        assert!(parse_front_csv("nonsense").is_none());
    }

    /// Runs a controller over a scripted load: point i costs `front[i] × load(t)` ms, with a
    /// deterministic ±4% jitter; returns the switch times and the points.
    fn script(
        front: &[f64],
        budget: f64,
        start: usize,
        seconds: f64,
        load: impl Fn(f64) -> f64,
    ) -> Vec<(f64, usize)> {
        let mut c = Controller::new(front.to_vec(), start, budget);
        let mut switches = Vec::new();
        let mut t = 0.0;
        let mut k = 0u32;
        while t < seconds {
            let jitter = 1.0 + 0.04 * (((k * 7919) % 101) as f64 / 50.0 - 1.0);
            let ms = front[c.current()] * load(t) * jitter;
            if let Some(i) = c.observe(ms, t) {
                switches.push((t, i));
            }
            t += ms / 1000.0;
            k += 1;
        }
        switches
    }

    #[test]
    fn the_controller_settles_under_a_constant_load_and_never_oscillates() {
        let front = [4.0, 6.0, 8.5, 13.0, 20.0];
        // Budget 10 ms: point 2 (8.5 ms) fits, point 3 (13) does not, with jitter either way.
        let sw = script(&front, 10.0, 4, 60.0, |_| 1.0);
        assert_eq!(sw.last().map(|s| s.1), Some(2), "{sw:?}");
        assert!(sw.len() <= 2, "it kept switching: {sw:?}");
        assert!(sw.windows(2).all(|w| w[1].0 - w[0].0 >= 2.0), "{sw:?}");
        // From the cheapest point it climbs and stops below the budget.
        let sw = script(&front, 10.0, 0, 60.0, |_| 1.0);
        assert_eq!(sw.last().map(|s| s.1), Some(2), "{sw:?}");
        // A budget a point's jitter straddles (8.5 ms ± 4% against 8.6): no flip-flop.
        let sw = script(&front, 8.6, 2, 60.0, |_| 1.0);
        assert!(sw.len() <= 1, "it oscillated: {sw:?}");
    }

    #[test]
    fn the_controller_follows_a_load_that_changes() {
        let front = [4.0, 6.0, 8.5, 13.0, 20.0];
        // The load doubles at 20 s and returns at 40 s.
        let load = |t: f64| if (20.0..40.0).contains(&t) { 2.0 } else { 1.0 };
        let sw = script(&front, 10.0, 2, 60.0, load);
        let at = |t: f64| sw.iter().rev().find(|s| s.0 <= t).map_or(2, |s| s.1);
        assert_eq!(at(19.0), 2, "{sw:?}");
        assert_eq!(at(39.0), 0, "under double load only the cheapest fits: {sw:?}");
        assert_eq!(
            at(59.0),
            2,
            "the load dropped: back to the best that fits: {sw:?}"
        );
        assert!(sw.windows(2).all(|w| w[1].0 - w[0].0 >= 2.0), "{sw:?}");
    }

    #[test]
    fn presets_read_the_registry() {
        let (_, k) = knob("shadow-size").unwrap();
        assert_eq!(Preset::Low.value(k), k.values[0]);
        assert_eq!(Preset::High.value(k), k.reference);
    }
}
