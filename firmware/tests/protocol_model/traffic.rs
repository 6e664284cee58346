//! The traffic on both links: a client that behaves like the SRC (a position command each
//! period, mode requests towards a goal that changes, jogs in manual, fault acknowledges with
//! different masks, table downloads good and bad), an ASC sending the elevation at 20 Hz, and
//! under each a hostile network (bit flips, truncation, broken stuffing, oversize frames,
//! garbage, replays of old frames, duplicates, reordering, frames split across scans, glued
//! frames, silences past the SRC timeout and past the 1 s resynchronisation, restarted
//! senders). The client reads the controller's last status, as an SRC would; it never looks at
//! the model.

use std::collections::{HashMap, VecDeque};

use firmware::image::LINK_BYTES;
use firmware::interlocks::Interlocks;
use firmware::protocol::{Mode, Status, StatusFlags};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::model::TRAVEL_NM;
use crate::wire::{self, body, ty, Point};

/// Bytes the generator puts into one scan's link buffer at most (the twin controller of the
/// harness needs a little room for its substitutes).
const SCAN_BUDGET: usize = LINK_BYTES - 16;

/// One frame on its way: its wire bytes (`00 … 00`) and, when it was built from a payload,
/// that payload (for corruptions that keep the CRC right).
#[derive(Clone, Debug)]
struct Unit {
    wire: Vec<u8>,
    payload: Option<Vec<u8>>,
}

impl Unit {
    fn from_payload(p: Vec<u8>) -> Self {
        Unit {
            wire: wire::stuff(&p),
            payload: Some(p),
        }
    }
}

fn pick<T: Copy>(r: &mut Pcg64Mcg, v: &[T]) -> T {
    v[r.random_range(0..v.len())]
}

/// Re-computes the CRC of a payload whose bytes were changed.
fn reseal(p: &mut [u8]) {
    let n = p.len();
    if n >= 2 {
        let crc = wire::CRC16.checksum(&p[..n - 2]);
        p[n - 2..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// A network that loses, damages, repeats and reorders frames of one link.
#[derive(Default)]
struct Net {
    history: VecDeque<Unit>,
    carry: Vec<u8>,
    held: Option<Unit>,
    silence: u32,
    /// Probability that a frame is damaged.
    p_corrupt: f64,
}

impl Net {
    fn corrupt(r: &mut Pcg64Mcg, u: &Unit) -> Vec<Unit> {
        let x = &u.wire[1..u.wire.len() - 1];
        let raw = |x: Vec<u8>| {
            let mut w = vec![0];
            w.extend(x);
            w.push(0);
            Unit {
                wire: w,
                payload: None,
            }
        };
        match r.random_range(0..11) {
            // Bit flips on the wire (a flip to 0x00 cuts the frame in two).
            0 | 1 => {
                let mut x = x.to_vec();
                for _ in 0..r.random_range(1..=3) {
                    let i = r.random_range(0..x.len());
                    x[i] ^= 1 << r.random_range(0..8);
                }
                let mut w = vec![0];
                w.extend(x);
                w.push(0);
                vec![Unit {
                    wire: w,
                    payload: None,
                }]
            }
            // Truncation.
            2 => vec![raw(x[..r.random_range(1..x.len().max(2))].to_vec())],
            // Broken stuffing: a block that runs past the delimiter.
            3 => {
                let mut x = x.to_vec();
                if r.random_bool(0.5) {
                    x.push(r.random_range(2..=0xFF));
                } else {
                    x[0] = (x.len() + r.random_range(1..20)).min(0xFF) as u8;
                }
                vec![raw(x)]
            }
            // Body bits flipped, CRC re-computed: fields out of range, wrong types, wrong seq.
            4 | 5 => match &u.payload {
                Some(p) => {
                    let mut p = p.clone();
                    let i = r.random_range(0..p.len() - 2);
                    p[i] ^= 1 << r.random_range(0..8);
                    reseal(&mut p);
                    vec![Unit::from_payload(p)]
                }
                None => vec![raw(x.to_vec())],
            },
            // Body padded or cut, CRC re-computed.
            6 => match &u.payload {
                Some(p) => {
                    let mut p = p.clone();
                    let n = p.len();
                    if r.random_bool(0.5) || n <= 5 {
                        p.insert(n - 2, r.random());
                    } else {
                        p.remove(n - 3);
                    }
                    reseal(&mut p);
                    vec![Unit::from_payload(p)]
                }
                None => vec![raw(x.to_vec())],
            },
            // Oversize (or exactly 128 bytes), with a good CRC.
            7 => {
                let n = pick(r, &[128usize, 129, 130, 131, 140, 200, 300]);
                let mut p: Vec<u8> = (0..n).map(|_| r.random()).collect();
                p[0] = pick(r, &[ty::POSITION, ty::CHUNK, ty::ELEVATION, 0x80, 0x55]);
                reseal(&mut p);
                vec![Unit::from_payload(p)]
            }
            // Line noise, and tiny payloads (shorter than a header).
            8 => {
                if r.random_bool(0.5) {
                    let n = r.random_range(1..40);
                    vec![raw((0..n).map(|_| r.random_range(1..=0xFF)).collect())]
                } else {
                    let n = r.random_range(1..5);
                    vec![Unit::from_payload(
                        (0..n).map(|_| r.random_range(0..=0xFF)).collect(),
                    )]
                }
            }
            // Glued to the next frame: the delimiters between them lost.
            9 => {
                let mut w = u.wire.clone();
                w.pop();
                vec![Unit {
                    wire: w,
                    payload: None,
                }]
            }
            // Empty frames around it (ignored by the receiver).
            _ => {
                let mut w = vec![0, 0, 0];
                w.extend_from_slice(&u.wire);
                w.push(0);
                vec![Unit {
                    wire: w,
                    payload: None,
                }]
            }
        }
    }

    /// Puts one scan's frames through the network; returns the bytes the receiver gets.
    fn deliver(&mut self, r: &mut Pcg64Mcg, units: Vec<Unit>) -> Vec<u8> {
        if self.silence > 0 {
            self.silence -= 1;
            return Vec::new();
        }
        let mut out_units: Vec<Unit> = Vec::new();
        for u in units {
            self.history.push_back(u.clone());
            if self.history.len() > 400 {
                self.history.pop_front();
            }
            if r.random_bool(0.01) {
                // Reordered: this frame is overtaken by the next one.
                if let Some(h) = self.held.replace(u) {
                    out_units.push(h);
                }
                continue;
            }
            if r.random_bool(self.p_corrupt) {
                out_units.extend(Self::corrupt(r, &u));
            } else {
                out_units.push(u.clone());
            }
            if r.random_bool(0.01) {
                out_units.push(u);
            }
            if let Some(h) = self.held.take() {
                out_units.push(h);
            }
        }
        if r.random_bool(0.02) && !self.history.is_empty() {
            // A replay of an old frame (recent or long ago).
            let i = if r.random_bool(0.5) {
                self.history.len() - 1 - r.random_range(0..self.history.len().min(8))
            } else {
                r.random_range(0..self.history.len())
            };
            let u = self.history[i].clone();
            let at = r.random_range(0..=out_units.len());
            out_units.insert(at, u);
        }
        let mut bytes = std::mem::take(&mut self.carry);
        for u in out_units {
            if bytes.len() + u.wire.len() > SCAN_BUDGET {
                break;
            }
            bytes.extend_from_slice(&u.wire);
        }
        if bytes.len() > 4 && r.random_bool(0.03) {
            // The tail of the last frame arrives in the next scan.
            let cut = r.random_range(bytes.len() / 2..bytes.len());
            self.carry = bytes.split_off(cut);
        }
        bytes
    }
}

/// One download as the client sends it: (type, body) in order.
type Plan = VecDeque<(u8, Vec<u8>)>;

struct SrcClient {
    seq: u16,
    goal: Mode,
    goal_left: u32,
    plan: Plan,
    cmd: [i32; 3],
    feed: u8,
    angle_udeg: i32,
    jog: Option<(u8, i16, u32)>,
    /// Tables the client tried to load, by CRC (for the offsets it must leave room for).
    tables: HashMap<u32, Vec<Point>>,
}

struct AscClient {
    seq: u16,
    next_at: Option<u32>,
    el_udeg: f64,
    target_udeg: f64,
    rate_udeg_per_s: f64,
    dwell_us: i64,
    dropout: u32,
}

/// Both links' traffic (see the module docs).
pub struct Traffic {
    rng: Pcg64Mcg,
    src: SrcClient,
    asc: AscClient,
    src_net: Net,
    asc_net: Net,
}

impl Traffic {
    /// Seeded traffic.
    pub fn new(seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x7AFF_1C00);
        let src_seq = rng.random();
        let asc_seq = rng.random();
        Self {
            src: SrcClient {
                seq: src_seq,
                goal: Mode::Auto,
                goal_left: 200,
                plan: Plan::new(),
                cmd: [0; 3],
                feed: 2,
                angle_udeg: 0,
                jog: None,
                tables: HashMap::new(),
            },
            asc: AscClient {
                seq: asc_seq,
                next_at: None,
                el_udeg: 45_000_000.0,
                target_udeg: 45_000_000.0,
                rate_udeg_per_s: 0.0,
                dwell_us: 2_000_000,
                dropout: 0,
            },
            src_net: Net {
                p_corrupt: 0.04,
                ..Net::default()
            },
            asc_net: Net {
                p_corrupt: 0.02,
                ..Net::default()
            },
            rng,
        }
    }

    /// The SRC link's bytes for the scan at `now_us`, given the last status the SRC read.
    pub fn src_bytes(&mut self, status: Option<&Status>) -> Vec<u8> {
        let r = &mut self.rng;
        let c = &mut self.src;
        let mut msgs: Vec<(u8, Vec<u8>)> = Vec::new();
        let mode = status.map_or(Mode::Off, |s| s.mode);

        c.goal_left = c.goal_left.saturating_sub(1);
        if c.goal_left == 0 {
            c.goal = pick(
                r,
                &[
                    Mode::Off,
                    Mode::Standby,
                    Mode::Standby,
                    Mode::Manual,
                    Mode::Manual,
                    Mode::Manual,
                    Mode::Auto,
                    Mode::Auto,
                    Mode::Auto,
                    Mode::Auto,
                ],
            );
            c.goal_left = r.random_range(100..600);
        }
        if c.plan.is_empty() && r.random_bool(0.006) {
            c.plan = plan_download(r, &mut c.tables);
        }

        // A y pair or z triple more than 0.6 mm apart trips its skew interlock as soon as a
        // position command sets equal targets; the operator realigns it first, in manual, by
        // jogging the jack furthest out towards the others.
        let realign = status.and_then(realign_jog);
        if realign.is_some() && mode != Mode::Fault {
            c.goal = Mode::Manual;
            c.goal_left = 50;
        }

        // The frame due this period.
        if mode == Mode::Fault && r.random_bool(0.25) {
            let (latched, active) = status.map_or(Default::default(), |s| {
                (s.latched_interlocks, s.active_interlocks)
            });
            let mask = match r.random_range(0..20) {
                // §3's mask: what is gone, plus FINAL_LIMIT (edge-latched, acknowledgeable while
                // its switch is held).
                0..=8 => ((latched - active) | (latched & Interlocks::FINAL_LIMIT)).bits(),
                // Without FINAL_LIMIT: it stays latched while the switch is held.
                9..=11 => (latched - active).bits(),
                12..=16 => u32::MAX,
                17 | 18 => {
                    let b = r.random_range(0..16);
                    latched.bits() & (1 << b)
                }
                _ => r.random(),
            };
            msgs.push((ty::FAULT_ACK, body::fault_ack(mask)));
        } else if !c.plan.is_empty() && r.random_bool(0.8) {
            if let Some(m) = c.plan.pop_front() {
                msgs.push(m);
            }
        } else if mode != c.goal && mode != Mode::Fault && r.random_bool(0.3) {
            msgs.push((ty::MODE, vec![c.goal as u8]));
        } else if let (Some((axis, speed)), Mode::Manual) = (realign, mode) {
            msgs.push((ty::JOG, body::jog(axis, speed)));
        } else if mode == Mode::Manual && (c.jog.is_some() || r.random_bool(0.02)) {
            let (axis, speed, left) = c.jog.unwrap_or_else(|| {
                (
                    r.random_range(0..7),
                    if r.random_bool(0.2) {
                        0
                    } else {
                        r.random_range(-1000..=1000)
                    },
                    r.random_range(5..100),
                )
            });
            c.jog = (left > 1).then_some((axis, speed, left - 1));
            msgs.push((ty::JOG, body::jog(axis, speed)));
        } else if r.random_bool(0.97) {
            msgs.push((ty::POSITION, position(r, c, status)));
        }

        // Now and then more frames in the same period, some of them nonsense.
        if r.random_bool(0.06) {
            for _ in 0..r.random_range(1..=3) {
                msgs.push(random_message(r, c, status));
            }
        }
        if r.random_bool(0.002) {
            // A flood of short frames: more acknowledgements than a scan can send.
            for _ in 0..r.random_range(12..=24) {
                let m = match r.random_range(0..4) {
                    0 => (ty::COMMIT, vec![]),
                    1 => (ty::MODE, vec![r.random_range(0..=5)]),
                    2 => (ty::FAULT_ACK, body::fault_ack(r.random())),
                    _ => (ty::JOG, body::jog(r.random_range(0..8), 0)),
                };
                msgs.push(m);
            }
        }

        // The sender's sequence counter: now and then restarted or jumping.
        if r.random_bool(0.002) {
            c.seq = match r.random_range(0..5) {
                0 => r.random(),
                1 => c.seq.wrapping_add(32_766),
                2 => c.seq.wrapping_add(32_767),
                3 => c.seq.wrapping_add(r.random_range(2..1000)),
                _ => c.seq.wrapping_sub(r.random_range(1..100)),
            };
        }
        let mut units = Vec::new();
        for (t, b) in msgs {
            units.push(Unit::from_payload(wire::payload(t, c.seq, &b)));
            c.seq = c.seq.wrapping_add(1);
        }
        if self.src_net.silence == 0 && r.random_bool(0.004) {
            let lengths = [
                2,
                4,
                5,
                6,
                10,
                r.random_range(20..48),
                49,
                50,
                51,
                r.random_range(52..120),
            ];
            self.src_net.silence = pick(r, &lengths);
        }
        self.src_net.deliver(r, units)
    }

    /// The elevation link's bytes for the scan at `now_us`.
    pub fn asc_bytes(&mut self, now_us: u32) -> Vec<u8> {
        let r = &mut self.rng;
        let a = &mut self.asc;
        let next = *a.next_at.get_or_insert(now_us);
        let due = now_us.wrapping_sub(next) < 1 << 31;
        if !due {
            return self.asc_net.deliver(r, Vec::new());
        }
        let late = now_us.wrapping_sub(next);
        a.next_at = Some(if late > 200_000 {
            now_us.wrapping_add(50_000)
        } else {
            next.wrapping_add(50_000)
        });
        // The antenna: dwell, then slew to a new elevation at up to 0.25 deg/s.
        let dt = 0.05;
        if (a.el_udeg - a.target_udeg).abs() < 1.0 {
            a.dwell_us -= 50_000;
            if a.dwell_us <= 0 {
                a.target_udeg = f64::from(r.random_range(5_000_000..89_000_000));
                a.rate_udeg_per_s = f64::from(r.random_range(10_000..250_000));
                a.dwell_us = r.random_range(0..5_000_000);
            }
        } else {
            let step = a.rate_udeg_per_s * dt;
            let d = a.target_udeg - a.el_udeg;
            a.el_udeg += d.clamp(-step, step);
        }
        if a.dropout > 0 {
            a.dropout -= 1;
            a.seq = a.seq.wrapping_add(1);
            return self.asc_net.deliver(r, Vec::new());
        }
        if r.random_bool(0.002) {
            let lengths = [3, 5, 6, 10, 19, 20, 21, r.random_range(22..60)];
            a.dropout = pick(r, &lengths);
        }
        if r.random_bool(0.001) {
            a.seq = r.random();
        }
        let mut el = a.el_udeg.round() as i32;
        if r.random_bool(0.01) {
            el = pick(r, &[-1, 90_000_001, i32::MIN, i32::MAX, 0, 90_000_000]);
        }
        let mut units = vec![Unit::from_payload(wire::payload(
            ty::ELEVATION,
            a.seq,
            &el.to_le_bytes(),
        ))];
        a.seq = a.seq.wrapping_add(1);
        if r.random_bool(0.005) {
            let t = pick(r, &[ty::POSITION, ty::MODE, 0x21, 0x80]);
            units.push(Unit::from_payload(wire::payload(t, a.seq, &[1, 2, 3, 4])));
            a.seq = a.seq.wrapping_add(1);
        }
        self.asc_net.deliver(r, units)
    }
}

/// The realigning jog (axis, speed ‰) for a skew the status shows, if one is needed.
fn realign_jog(s: &Status) -> Option<(u8, i16)> {
    let p = s.jack_position_nm.map(i64::from);
    let toward = |from: i64, to: i64| if to > from { 300 } else { -300 };
    if (p[1] - p[2]).abs() > 600_000 {
        return Some((1, toward(p[1], p[2])));
    }
    let z = [p[3], p[4], p[5]];
    let mean = z.iter().sum::<i64>() / 3;
    let (i, far) = z
        .iter()
        .enumerate()
        .max_by_key(|(_, v)| (**v - mean).abs())
        .map(|(i, v)| (i, *v))?;
    let spread = z.iter().max()? - z.iter().min()?;
    (spread > 600_000).then(|| (3 + i as u8, toward(far, mean)))
}

/// Smallest and largest (y, z) offset of the table the status reports (zero for the built-in).
fn offset_hull(c: &SrcClient, status: Option<&Status>) -> [(i64, i64); 2] {
    let pts = status
        .filter(|s| s.flags.contains(StatusFlags::TABLE_DOWNLOADED))
        .and_then(|s| c.tables.get(&s.table_crc));
    match pts {
        Some(pts) if !pts.is_empty() => {
            let f = |g: fn(&Point) -> i32| {
                let lo = pts.iter().map(g).min().unwrap_or(0);
                let hi = pts.iter().map(g).max().unwrap_or(0);
                (i64::from(lo), i64::from(hi))
            };
            [f(|p| p.y_nm), f(|p| p.z_nm)]
        }
        _ => [(0, 0), (0, 0)],
    }
}

/// A position command: mostly a smooth track inside the travel (leaving room for the table
/// offsets), sometimes a step, outside the travel, exactly at a limit, or at the edge of what
/// the offsets leave.
fn position(r: &mut Pcg64Mcg, c: &mut SrcClient, status: Option<&Status>) -> Vec<u8> {
    let hull = offset_hull(c, status);
    let auto = status.is_some_and(|s| s.mode == Mode::Auto);
    let room = |a: usize| -> (i64, i64) {
        let (lo, hi) = TRAVEL_NM[a];
        let (olo, ohi) = if a == 0 || !auto { (0, 0) } else { hull[a - 1] };
        (lo - olo.min(0) + 1_000_000, hi - ohi.max(0) - 1_000_000)
    };
    let class = r.random_range(0..100);
    for (a, cmd) in c.cmd.iter_mut().enumerate() {
        let (lo, hi) = room(a);
        if lo < hi {
            let step = if class < 80 { 20_000 } else { 5_000_000 };
            let v = i64::from(*cmd) + r.random_range(-step..=step);
            *cmd = v.clamp(lo, hi) as i32;
        }
    }
    let mut p = c.cmd;
    let a = r.random_range(0..3);
    let (lo, hi) = TRAVEL_NM[a];
    if (85..90).contains(&class) {
        p[a] = match r.random_range(0..4) {
            0 => (hi + r.random_range(1..5_000_000)) as i32,
            1 => (lo - r.random_range(1..5_000_000)) as i32,
            2 => i32::MAX,
            _ => i32::MIN,
        };
    } else if (90..95).contains(&class) {
        let d = pick(r, &[0i64, 1, 29, 30, 31, 59, 60, 61, 1_000]);
        let edge = if r.random_bool(0.5) { hi } else { lo };
        p[a] = (edge + if r.random_bool(0.5) { d } else { -d }) as i32;
    } else if class >= 95 && a > 0 {
        let (olo, ohi) = hull[a - 1];
        p[a] = if r.random_bool(0.5) {
            hi - ohi + r.random_range(-500..=500)
        } else {
            lo - olo + r.random_range(-500..=500)
        } as i32;
    }
    if r.random_bool(0.02) {
        if r.random_bool(0.6) {
            c.feed = r.random_range(1..=3);
            c.angle_udeg = 0;
        } else {
            c.feed = 0;
            c.angle_udeg = r.random_range(0..360_000_000);
        }
    }
    let (mut feed, mut angle) = (c.feed, c.angle_udeg);
    if r.random_bool(0.01) {
        // Out of range: the codec refuses it.
        (feed, angle) = pick(
            r,
            &[
                (4, 0),
                (2, 1),
                (0, 360_000_000),
                (0, -1),
                (255, 0),
                (1, i32::MIN),
            ],
        );
    }
    body::position(p[0], p[1], p[2], feed, angle)
}

/// A message of any type with any fields, many of them out of range.
fn random_message(r: &mut Pcg64Mcg, c: &mut SrcClient, status: Option<&Status>) -> (u8, Vec<u8>) {
    match r.random_range(0..9) {
        0 => (ty::POSITION, position(r, c, status)),
        1 => (ty::MODE, vec![pick(r, &[0, 1, 2, 3, 3, 4, 5, 255])]),
        2 => (ty::FAULT_ACK, body::fault_ack(r.random())),
        3 => (
            ty::JOG,
            body::jog(
                pick(r, &[0, 3, 6, 7, 255]),
                pick(r, &[0, 500, -1000, 1000, 1001, -1001, i16::MIN]),
            ),
        ),
        4 => (
            ty::BEGIN,
            body::begin(pick(r, &[0, 1, 2, 50, 91, 92, 65535]), r.random()),
        ),
        5 => {
            let n = pick(r, &[0u8, 1, 2, 3, 255]);
            let pts: Vec<Point> = (0..n.min(2))
                .map(|_| Point {
                    el_udeg: r.random_range(0..90_000_000),
                    y_nm: r.random_range(-1_000_000..1_000_000),
                    z_nm: r.random_range(-1_000_000..1_000_000),
                })
                .collect();
            (ty::CHUNK, body::chunk(r.random_range(0..4), n, &pts))
        }
        6 => (ty::COMMIT, vec![]),
        7 => (
            pick(r, &[0x00, 0x05, 0x13, 0x20, 0x80, 0x81, 0xFF]),
            vec![1, 2, 3],
        ),
        _ => {
            let t = pick(
                r,
                &[
                    ty::POSITION,
                    ty::MODE,
                    ty::FAULT_ACK,
                    ty::JOG,
                    ty::BEGIN,
                    ty::COMMIT,
                ],
            );
            let n = r.random_range(0..20);
            (t, (0..n).map(|_| r.random()).collect())
        }
    }
}

/// A table and how it is sent: good, or with one defect of §3 (CRC, order, beyond the count,
/// not increasing, elevation or offset out of range, early commit, interleaved begin, no
/// begin, commit twice).
fn plan_download(r: &mut Pcg64Mcg, tables: &mut HashMap<u32, Vec<Point>>) -> Plan {
    let n: usize = match r.random_range(0..20) {
        0 => 1,
        1..=13 => r.random_range(2..=8),
        14..=17 => r.random_range(9..=40),
        _ => 91,
    };
    let start = r.random_range(0..10_000_000i64);
    let step = (90_000_000 - start) / n as i64;
    let mut pts: Vec<Point> = (0..n)
        .map(|i| {
            let el = start + i as i64 * step + r.random_range(0..step.max(2) / 2);
            let off = |a: usize, r: &mut Pcg64Mcg| -> i32 {
                let (lo, hi) = TRAVEL_NM[a];
                match r.random_range(0..20) {
                    0 => hi as i32,
                    1 => lo as i32,
                    2 => (hi - r.random_range(0..1_000_000)) as i32,
                    _ => r.random_range(-10_000_000..10_000_000),
                }
            };
            Point {
                el_udeg: el as i32,
                y_nm: off(1, r),
                z_nm: off(2, r),
            }
        })
        .collect();
    // An offset outside the travel (6) and elevations not increasing (4) reach a commit only
    // if the whole download gets through, a few times in 40,000 scans at one share in eleven
    // (fewer since the resolver cross-check trips on the plant's frozen readings): they have
    // two shares each.
    let defect = if r.random_bool(0.5) {
        0
    } else {
        match r.random_range(1..=13) {
            12 => 6,
            13 => 4,
            d => d,
        }
    };
    let k = r.random_range(0..n);
    match defect {
        4 if n > 1 => {
            let k = k.max(1);
            pts[k].el_udeg = pts[k - 1].el_udeg + pick(r, &[0, 1, 7, 8, 15, 16, -5]);
        }
        5 => pts[k].el_udeg = pick(r, &[-1, 90_000_001, i32::MIN]),
        6 => {
            let (lo, hi) = TRAVEL_NM[1 + r.random_range(0..2)];
            let v = if r.random_bool(0.5) {
                hi + pick(r, &[1, 30, 31, 60, 1_000])
            } else {
                lo - pick(r, &[1, 30, 31, 60, 1_000])
            };
            if r.random_bool(0.5) {
                pts[k].y_nm = v as i32;
            } else {
                pts[k].z_nm = v as i32;
            }
        }
        _ => {}
    }
    let crc = wire::table_crc(&pts);
    tables.insert(crc, pts.clone());
    let mut announced = n as u16;
    let mut begin_crc = crc;
    match defect {
        1 => begin_crc ^= 1 << r.random_range(0..32),
        3 => announced -= u16::from(n > 1),
        _ => {}
    }
    let mut plan = Plan::new();
    if defect != 9 {
        plan.push_back((ty::BEGIN, body::begin(announced, begin_crc)));
    }
    let mut chunks: Vec<(u8, Vec<u8>)> = pts
        .chunks(2)
        .enumerate()
        .map(|(i, c)| (ty::CHUNK, body::chunk((2 * i) as u16, c.len() as u8, c)))
        .collect();
    let m = chunks.len();
    match defect {
        2 if m > 1 => {
            let i = r.random_range(0..m);
            if r.random_bool(0.5) {
                let dup = chunks[i].clone();
                chunks.insert(i + 1, dup);
            } else {
                chunks.swap(i, (i + 1) % m);
            }
        }
        7 => chunks.insert(r.random_range(0..m), (ty::COMMIT, vec![])),
        8 => {
            let b = (ty::BEGIN, body::begin(r.random_range(1..=91), r.random()));
            chunks.insert(r.random_range(0..m), b);
        }
        _ => {}
    }
    plan.extend(chunks);
    plan.push_back((ty::COMMIT, vec![]));
    if defect == 10 {
        plan.push_back((ty::COMMIT, vec![]));
    }
    if defect == 11 {
        // Resent whole after an interruption: begin again and send everything.
        let again: Vec<_> = plan.iter().cloned().collect();
        plan.extend(again);
    }
    plan
}
