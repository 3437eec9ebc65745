//! The simulation campaign of the certificate soundness tests (tests/certificate_soundness.rs
//! describes it): pairs of trajectories whose controls stay in given control sets, simulated
//! independently of the engine, checked against the separation and against the certificate's
//! own bound along its directions. Shared with tests/robustness.rs, which runs it on random
//! certified systems.

use super::{membership, sqrtm, Mat, Rng, Simulator, Vector};
use reachguard::report::SetReport;
use reachguard::scenario::{PreparedAircraft, PreparedScenario};
use reachguard::solve::{Certificate, SolveReport};

/// Simulation pieces (controls constant on each) per sample interval.
pub const SIM_PIECES_PER_SAMPLE: usize = 4;
/// Relative slack of the separation check.
pub const RELATIVE_SLACK: f64 = 1e-9;
/// How many of the certificate's tightest samples and intervals the adversary aims at.
const TIGHTEST: usize = 8;

/// An ellipsoid `E(c, S)` with `S^{1/2}`.
pub struct Set {
    pub center: Vector,
    pub shape: Mat,
    root: Mat,
}

impl Set {
    pub fn new(center: Vector, shape: Mat) -> Self {
        let root = sqrtm(&shape);
        Set { center, shape, root }
    }

    pub fn from_report(r: &SetReport) -> Self {
        let m = r.center.len();
        assert!(r.shape.len() == m && r.shape.iter().all(|row| row.len() == m), "malformed set report");
        Set::new(Vector::from_column_slice(&r.center), Mat::from_fn(m, m, |i, j| r.shape[i][j]))
    }

    /// The point of the set maximising `<g, x>` (the centre if `S g = 0`).
    fn extremal(&self, g: &Vector) -> Vector {
        let v = &self.root * g;
        let norm = v.norm();
        if norm > 0.0 {
            &self.center + &self.root * (v / norm)
        } else {
            self.center.clone()
        }
    }

    /// `c + S^{1/2} z`.
    pub fn at(&self, z: &Vector) -> Vector {
        &self.center + &self.root * z
    }
}

/// One aircraft, ready for simulation in deviation coordinates on the fine grid.
struct Plant {
    name: String,
    n: usize,
    m: usize,
    sim: Simulator,
    /// `Phi(h)'` and `Gamma'` of one piece.
    piece_t: Mat,
    gamma_t: Mat,
    axes: Vec<usize>,
    trim_state: Vector,
    trim_rate: Vector,
    /// Initial set, deviation coordinates.
    initial: Set,
    /// Control set, deviation coordinates.
    control: Set,
    /// Nominal world positions (centre of the initial set, centre of the control set) at every
    /// fine time point.
    nominal: Vec<Vector>,
}

impl Plant {
    /// `control` is in absolute units.
    fn new(a: &PreparedAircraft, control: &Set, h: f64, pieces: usize) -> Self {
        assert_eq!(a.problem.inputs.len(), 1, "{}: disturbances are not simulated here", a.name);
        let model = &a.model;
        let sim = Simulator::new(&a.problem, h);
        let piece_t = sim.phi.transpose();
        let gamma_t = sim.gamma[0].transpose();
        let initial = Set::new(a.initial_set.center() - model.trim_at(0.0), a.initial_set.shape().clone());
        let control = Set::new(&control.center - &model.trim_input, control.shape.clone());
        let mut plant = Plant {
            name: a.name.clone(),
            n: model.state_dim(),
            m: model.input_dim(),
            sim,
            piece_t,
            gamma_t,
            axes: model.position_axes.clone(),
            trim_state: model.trim_state.clone(),
            trim_rate: model.trim_rate.clone(),
            initial,
            control,
            nominal: Vec::new(),
        };
        let mut x = plant.initial.center.clone();
        let mut nominal = vec![plant.world_position(&x, 0.0)];
        for j in 0..pieces {
            x = plant.sim.step(&x, std::slice::from_ref(&plant.control.center));
            nominal.push(plant.world_position(&x, (j + 1) as f64 * h));
        }
        plant.nominal = nominal;
        plant
    }

    fn world_position(&self, deviation: &Vector, t: f64) -> Vector {
        Vector::from_iterator(
            self.axes.len(),
            self.axes.iter().map(|&i| deviation[i] + self.trim_state[i] + t * self.trim_rate[i]),
        )
    }

    fn embed(&self, l_pos: &Vector) -> Vector {
        let mut l = Vector::zeros(self.n);
        for (k, &axis) in self.axes.iter().enumerate() {
            l[axis] = l_pos[k];
        }
        l
    }

    /// World positions at every fine time point (`pieces + 1`). `target`: push furthest along
    /// the position direction `l_pos` at fine index `T` (initial point and controls before `T`),
    /// then bang-bang. Otherwise the initial point is on the boundary (`interior` false) or
    /// inside, and the controls bang-bang with random switches or, if `interior`, random inside.
    fn simulate(
        &self,
        pieces: usize,
        h: f64,
        target: Option<(usize, &Vector)>,
        interior: bool,
        rng: &mut Rng,
    ) -> Vec<Vector> {
        let mut gains: Vec<Vector> = Vec::new();
        let mut x = match target {
            Some((big_t, l_pos)) => {
                // w = Phi(T - j h)' l for j = T, T-1, ...; the piece j contributes
                // Phi(T - (j+1) h) Gamma u_j to x(T), so its best u_j maximises <Gamma' w_{j+1}, u>.
                let mut w = self.embed(l_pos);
                gains = vec![Vector::zeros(self.m); big_t];
                for j in (0..big_t).rev() {
                    gains[j] = &self.gamma_t * &w;
                    w = &self.piece_t * &w;
                }
                self.initial.extremal(&w)
            }
            None if interior => self.initial.at(&rng.in_ball(self.n)),
            None => self.initial.at(&rng.unit(self.n)),
        };
        let mut z = rng.unit(self.m);
        let mut positions = Vec::with_capacity(pieces + 1);
        positions.push(self.world_position(&x, 0.0));
        for j in 0..pieces {
            let u = if j < gains.len() {
                self.control.extremal(&gains[j])
            } else if interior {
                self.control.at(&rng.in_ball(self.m))
            } else {
                if rng.uniform() < 0.1 {
                    z = rng.unit(self.m);
                }
                self.control.at(&z)
            };
            x = self.sim.step(&x, std::slice::from_ref(&u));
            positions.push(self.world_position(&x, (j + 1) as f64 * h));
        }
        positions
    }
}

/// The world support of the positions an aircraft reaches at fine index `T` with controls
/// constant on the pieces, as a function of the position direction `l`:
/// `rho(l) = <lin, l> + sum_i |M_i l|` (blocks `M_i`: the initial set's, then one per piece).
struct SupportMap {
    lin: Vector,
    stack: Mat,
    block_rows: Vec<usize>,
}

impl SupportMap {
    fn norms(&self, l: &Vector) -> f64 {
        let y = &self.stack * l;
        let mut total = 0.0;
        let mut row = 0;
        for &rows in &self.block_rows {
            total += y.rows(row, rows).norm();
            row += rows;
        }
        total
    }
}

impl Plant {
    fn support_map(&self, target: usize, h: f64) -> SupportMap {
        let p = self.axes.len();
        // w = Phi(T - (j+1) h)' E for j = T-1, ..., 0 (E embeds position directions).
        let mut w = Mat::from_fn(self.n, p, |i, k| if self.axes[k] == i { 1.0 } else { 0.0 });
        let t = target as f64 * h;
        let mut lin =
            Vector::from_iterator(p, self.axes.iter().map(|&i| self.trim_state[i] + t * self.trim_rate[i]));
        let mut stack = Mat::zeros(self.n + target * self.m, p);
        let mut block_rows = vec![self.n];
        for j in (0..target).rev() {
            let g = &self.gamma_t * &w;
            lin += g.transpose() * &self.control.center;
            stack.view_mut((self.n + j * self.m, 0), (self.m, p)).copy_from(&(&self.control.root * &g));
            w = &self.piece_t * &w;
        }
        block_rows.extend(std::iter::repeat_n(self.m, target));
        lin += w.transpose() * &self.initial.center;
        stack.view_mut((0, 0), (self.n, p)).copy_from(&(&self.initial.root * &w));
        SupportMap { lin, stack, block_rows }
    }
}

/// `min <l, p_second> - max <l, p_first>` over the positions reachable at one time: its
/// maximum over unit `l` is the distance of the two reachable position sets (when they are
/// apart), and the extremal controls along the maximiser realise it.
fn gap(maps: &[SupportMap; 2], l: &Vector) -> f64 {
    (&maps[1].lin - &maps[0].lin).dot(l) - maps[0].norms(l) - maps[1].norms(l)
}

/// Hill climbing on the unit sphere for the direction of largest `gap` (a concave function of
/// `l`), from the best of `starts`.
fn closest_direction(maps: &[SupportMap; 2], starts: &[Vector], rng: &mut Rng) -> (Vector, f64) {
    let p = maps[0].lin.len();
    let mut best = starts[0].clone();
    let mut value = gap(maps, &best);
    for s in &starts[1..] {
        let v = gap(maps, s);
        if v > value {
            (best, value) = (s.clone(), v);
        }
    }
    let mut step = 0.5;
    while step > 1e-7 {
        let mut improved = false;
        for _ in 0..4 * p {
            let candidate = (&best + rng.unit(p) * step).normalize();
            let v = gap(maps, &candidate);
            if v > value {
                (best, value) = (candidate, v);
                improved = true;
                break;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    (best, value)
}

/// For every fine time point, the direction of closest approach of the two reachable position
/// sets and their `gap` along it.
fn sweep(plants: &[Plant; 2], pieces: usize, h: f64, rng: &mut Rng) -> Vec<(Vector, f64)> {
    let p = plants[0].axes.len();
    let mut out: Vec<(Vector, f64)> = Vec::with_capacity(pieces + 1);
    for target in 0..=pieces {
        let maps = [plants[0].support_map(target, h), plants[1].support_map(target, h)];
        let nominal = unit_or_random(&plants[1].nominal[target] - &plants[0].nominal[target], rng);
        let mut starts = vec![nominal];
        if let Some((previous, _)) = out.last() {
            starts.push(previous.clone());
        }
        for k in 0..p {
            for sign in [1.0, -1.0] {
                starts.push(Vector::from_fn(p, |i, _| if i == k { sign } else { 0.0 }));
            }
        }
        out.push(closest_direction(&maps, &starts, rng));
    }
    out
}

/// How a pair plays.
enum Kind {
    /// Initial points on the boundary, bang-bang controls with random switches.
    BangBang,
    /// Initial points and controls inside the sets.
    Interior,
    /// Both aircraft push towards each other at fine index `target` along `l` (position space,
    /// from the first towards the second; the second plays `-l`).
    Towards { target: usize, l: Vector, why: &'static str },
}

/// The certificate's tightest samples and intervals: `(fine index range, direction)`.
fn tightest(cert: &Certificate, dim: usize) -> Vec<(usize, usize, Vector)> {
    let pair = &cert.pairs[0];
    let mut all: Vec<(f64, usize, bool)> =
        pair.sample_margins.iter().enumerate().map(|(j, &m)| (m, j, false)).collect();
    all.extend(pair.interval_margins.iter().enumerate().map(|(j, &m)| (m, j, true)));
    all.retain(|(m, j, _)| m.is_finite() && *j > 0);
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all.iter()
        .take(TIGHTEST)
        .map(|&(_, j, interval)| {
            let l = Vector::from_column_slice(&pair.directions[j * dim..(j + 1) * dim]);
            let first = j * SIM_PIECES_PER_SAMPLE;
            (first, if interval { first + SIM_PIECES_PER_SAMPLE } else { first }, l)
        })
        .collect()
}

fn unit_or_random(v: Vector, rng: &mut Rng) -> Vector {
    let norm = v.norm();
    if norm > 1e-12 {
        v / norm
    } else {
        rng.unit(v.len())
    }
}

/// What the adversary knows: the encounter, the certificate's tightest points and the sweep.
struct Aims<'a> {
    tau_fine: usize,
    pieces: usize,
    tight: &'a [(usize, usize, Vector)],
    sweep: &'a [(Vector, f64)],
    /// Fine indices of the sweep, smallest gap first.
    closest_first: &'a [usize],
}

fn kind_of(t: usize, plants: &[Plant; 2], aims: &Aims<'_>, rng: &mut Rng) -> Kind {
    let pieces = aims.pieces;
    let nominal_l =
        |k: usize, rng: &mut Rng| unit_or_random(&plants[1].nominal[k] - &plants[0].nominal[k], rng);
    let near = |centre: usize, spread: f64, rng: &mut Rng| {
        ((centre as f64 + spread * pieces as f64 * rng.normal()).round().max(0.0) as usize).min(pieces)
    };
    let closest =
        |target: usize, why: &'static str| Kind::Towards { target, l: aims.sweep[target].0.clone(), why };
    let round = t / 8;
    match t % 8 {
        0 => Kind::BangBang,
        1 => Kind::Interior,
        2 => Kind::Towards {
            target: aims.tau_fine,
            l: nominal_l(aims.tau_fine, rng),
            why: "encounter, nominal",
        },
        3 if round % 2 == 0 => {
            let target = near(aims.tau_fine, 0.05, rng);
            Kind::Towards { target, l: nominal_l(target, rng), why: "near encounter, nominal" }
        }
        3 => {
            let target = near(aims.tau_fine, 0.05, rng);
            let l = nominal_l(target, rng) + rng.unit(plants[0].axes.len()) * 0.3;
            Kind::Towards { target, l: unit_or_random(l, rng), why: "near encounter, perturbed nominal" }
        }
        4 if !aims.tight.is_empty() => {
            let (first, last, l) = &aims.tight[round % aims.tight.len()];
            let target = (first + (rng.uniform() * (last - first + 1) as f64) as usize).min(*last);
            Kind::Towards { target, l: l.clone(), why: "tightest certificate margin, its direction" }
        }
        5 => {
            let ranks = aims.closest_first.len().min(32);
            closest(aims.closest_first[round % ranks], "closest approach, closest direction")
        }
        6 => closest(near(aims.closest_first[0], 0.02, rng), "near closest approach, closest direction"),
        _ => closest(
            (rng.uniform() * (pieces + 1) as f64) as usize % (pieces + 1),
            "anywhere, closest direction",
        ),
    }
}

/// The closest approach of the whole campaign.
#[derive(Debug, Clone)]
pub struct Closest {
    pub distance: f64,
    pub pair: usize,
    pub time: f64,
    pub how: String,
    pub positions: [Vector; 2],
}

pub struct Campaign {
    pub closest: Closest,
    /// Pairs that came closer than the separation (less the slack).
    pub violating_pairs: usize,
    /// Most a gap along a certificate direction fell short of `separation + margin` (m), where.
    pub worst_bound_excess: f64,
    pub worst_bound_at: String,
    /// The sweep's closest approach of the reachable position sets: `(time, gap)`.
    pub predicted: (f64, f64),
}

/// Simulates the pairs with control sets `controls` (absolute units) and checks them against
/// `certificate` (the certificate of the tubes of exactly these sets).
pub fn campaign(
    prepared: &PreparedScenario,
    report: &SolveReport,
    controls: [&SetReport; 2],
    certificate: &Certificate,
    seed: u64,
    pairs: usize,
) -> Campaign {
    let samples = prepared.grid.samples;
    let pieces = samples * SIM_PIECES_PER_SAMPLE;
    let h = prepared.grid.sample_step() / SIM_PIECES_PER_SAMPLE as f64;
    let plants = [0, 1].map(|i| Plant::new(&prepared.aircraft[i], &Set::from_report(controls[i]), h, pieces));
    let dim = plants[0].axes.len();
    assert_eq!(dim, plants[1].axes.len());
    let d = report.separation;
    let tau_fine = report.encounter.sample * SIM_PIECES_PER_SAMPLE;
    let tight = tightest(certificate, dim);
    let mut rng = Rng::new(seed);
    let sweep = sweep(&plants, pieces, h, &mut rng);
    let mut closest_first: Vec<usize> = (0..=pieces).collect();
    closest_first.sort_by(|&a, &b| sweep[a].1.total_cmp(&sweep[b].1));
    let predicted = closest_first[0];
    let aims = Aims { tau_fine, pieces, tight: &tight, sweep: &sweep, closest_first: &closest_first };
    let pair_cert = &certificate.pairs[0];
    assert_eq!(pair_cert.pair, [plants[0].name.clone(), plants[1].name.clone()]);
    assert_eq!(pair_cert.sample_margins.len(), samples + 1);
    let cert_direction = |j: usize| Vector::from_column_slice(&pair_cert.directions[j * dim..(j + 1) * dim]);
    let directions: Vec<Vector> = (0..=samples).map(cert_direction).collect();

    let mut closest: Option<Closest> = None;
    let mut violating_pairs = 0;
    let mut worst_bound_excess = f64::NEG_INFINITY;
    let mut worst_bound_at = String::new();
    let mut broken: Option<String> = None;
    for t in 0..pairs {
        let kind = kind_of(t, &plants, &aims, &mut rng);
        let how = kind_text(&kind, h);
        let paths: Vec<Vec<Vector>> = match &kind {
            Kind::BangBang | Kind::Interior => {
                let interior = matches!(kind, Kind::Interior);
                plants.iter().map(|p| p.simulate(pieces, h, None, interior, &mut rng)).collect()
            }
            Kind::Towards { target, l, .. } => {
                let away = -l;
                vec![
                    plants[0].simulate(pieces, h, Some((*target, l)), false, &mut rng),
                    plants[1].simulate(pieces, h, Some((*target, &away)), false, &mut rng),
                ]
            }
        };
        let mut violated = false;
        for j in 0..=pieces {
            let (p0, p1) = (&paths[0][j], &paths[1][j]);
            let gap = p1 - p0;
            let distance = gap.norm();
            if distance < d * (1.0 - RELATIVE_SLACK) {
                violated = true;
            }
            if closest.as_ref().is_none_or(|c| distance < c.distance) {
                closest = Some(Closest {
                    distance,
                    pair: t,
                    time: j as f64 * h,
                    how: how.clone(),
                    positions: [p0.clone(), p1.clone()],
                });
            }
            // The certificate's own bound: at sample j/4 its sample margin, and on each interval
            // [t_s, t_{s+1}] containing the point its interval margin, along that sample's l.
            let scale = 1.0 + d + p0.norm() + p1.norm();
            let mut check = |s: usize, margin: f64, what: &str| {
                let excess = d + margin - directions[s].dot(&gap);
                if excess > worst_bound_excess {
                    worst_bound_excess = excess;
                    worst_bound_at = format!(
                        "pair {t} ({how}) at t = {:.6} s, {what} {s} (margin {margin:.6e}): gap along l {:.9}, \
                         required {:.9}",
                        j as f64 * h,
                        directions[s].dot(&gap),
                        d + margin
                    );
                }
                let ok = excess <= RELATIVE_SLACK * scale;
                if !ok && broken.is_none() {
                    broken = Some(format!(
                        "pair {t} ({how}) at t = {:.6} s, {what} {s} (margin {margin:.6e}): gap along l \
                         {:.9} < required {:.9}",
                        j as f64 * h,
                        directions[s].dot(&gap),
                        d + margin
                    ));
                }
                ok
            };
            let mut within = true;
            if j % SIM_PIECES_PER_SAMPLE == 0 {
                let s = j / SIM_PIECES_PER_SAMPLE;
                within &= check(s, pair_cert.sample_margins[s], "sample");
                if s > 0 {
                    within &= check(s - 1, pair_cert.interval_margins[s - 1], "interval");
                }
            }
            if j < pieces {
                let s = j / SIM_PIECES_PER_SAMPLE;
                within &= check(s, pair_cert.interval_margins[s], "interval");
            }
            assert!(
                within,
                "{}: a simulated pair broke the certificate's bound: {}",
                report.scenario.as_deref().unwrap_or("?"),
                broken.as_deref().unwrap_or("?")
            );
        }
        violating_pairs += usize::from(violated);
    }
    Campaign {
        closest: closest.unwrap(),
        violating_pairs,
        worst_bound_excess,
        worst_bound_at,
        predicted: (predicted as f64 * h, sweep[predicted].1),
    }
}

fn kind_text(kind: &Kind, h: f64) -> String {
    match kind {
        Kind::BangBang => "boundary initial points, bang-bang controls".to_string(),
        Kind::Interior => "interior initial points and controls".to_string(),
        Kind::Towards { target, l, why } => {
            format!("towards each other at t = {:.4} s along {:?} ({why})", *target as f64 * h, l.as_slice())
        }
    }
}

pub fn describe(c: &Closest) -> String {
    format!(
        "{:.9} m at t = {:.4} s in pair {} ({}); positions {:?} and {:?}",
        c.distance,
        c.time,
        c.pair,
        c.how,
        c.positions[0].as_slice(),
        c.positions[1].as_slice()
    )
}

/// Every point of the synthesised set lies in the original one (sampled boundary points).
pub fn check_containment(name: &str, synthesised: &SetReport, original: &SetReport, rng: &mut Rng) {
    let (inner, outer) = (Set::from_report(synthesised), Set::from_report(original));
    let m = inner.center.len();
    let mut worst = 0.0_f64;
    for k in 0..2_000 + 2 * m {
        let z = if k < 2 * m {
            let mut axis = Vector::zeros(m);
            axis[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
            axis
        } else {
            rng.unit(m)
        };
        let r = membership(&outer.shape, &outer.center, &inner.at(&z)).unwrap();
        worst = worst.max(r);
    }
    eprintln!(
        "{name}: synthesised control set in the original: worst relative membership 1 {:+.3e}",
        worst - 1.0
    );
    assert!(worst <= 1.0 + 1e-6, "{name}: the synthesised control set leaves the original ({worst})");
}
