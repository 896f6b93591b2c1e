//! A minimal ArduPilot DataFlash (`.bin`) writer for simulated System ID flights: FMT, FMTU and
//! MULT first, then PARM, RATE, SIDS and SIDD as ArduCopter 4.5 lays them out
//! (`libraries/AP_AHRS/LogStructure.h`, `ArduCopter/Log.cpp`).
#![allow(dead_code)]

use super::flight::Flight;

/// A field value as written.
pub enum F<'a> {
    Q(u64),
    B(u8),
    Bs(i8),
    H(u16),
    Fl(f32),
    D(f64),
    N(&'a str),
    Ntiny(&'a str),
}

#[derive(Default)]
pub struct Writer {
    pub buf: Vec<u8>,
}

fn padded(s: &str, n: usize) -> Vec<u8> {
    let mut v = s.as_bytes().to_vec();
    v.resize(n, 0);
    v
}

impl Writer {
    pub fn fmt(&mut self, ty: u8, len: u8, name: &str, format: &str, labels: &str) {
        self.buf.extend([0xA3, 0x95, 0x80, ty, len]);
        self.buf.extend(padded(name, 4));
        self.buf.extend(padded(format, 16));
        self.buf.extend(padded(labels, 64));
    }
    pub fn msg(&mut self, ty: u8, fields: &[F]) {
        self.buf.extend([0xA3, 0x95, ty]);
        for f in fields {
            match f {
                F::Q(x) => self.buf.extend(x.to_le_bytes()),
                F::B(x) => self.buf.push(*x),
                F::Bs(x) => self.buf.push(*x as u8),
                F::H(x) => self.buf.extend(x.to_le_bytes()),
                F::Fl(x) => self.buf.extend(x.to_le_bytes()),
                F::D(x) => self.buf.extend(x.to_le_bytes()),
                F::N(s) => self.buf.extend(padded(s, 16)),
                F::Ntiny(s) => self.buf.extend(padded(s, 4)),
            }
        }
    }
}

pub const PARM: u8 = 64;
pub const RATE: u8 = 65;
pub const SIDD: u8 = 66;
pub const SIDS: u8 = 67;
pub const FMTU: u8 = 177;
pub const MULT: u8 = 172;

/// The header every simulated log starts with.
pub fn header(w: &mut Writer) {
    w.fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
    w.fmt(MULT, 3 + 8 + 1 + 8, "MULT", "Qbd", "TimeUS,Id,Mult");
    w.fmt(FMTU, 3 + 8 + 1 + 16 + 16, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds");
    w.fmt(PARM, 3 + 8 + 16 + 4, "PARM", "QNf", "TimeUS,Name,Value");
    w.fmt(
        RATE,
        3 + 8 + 13 * 4,
        "RATE",
        "Qfffffffffffff",
        "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut,AOutSlew",
    );
    w.fmt(SIDD, 3 + 8 + 9 * 4, "SIDD", "Qfffffffff", "TimeUS,Time,Targ,F,Gx,Gy,Gz,Ax,Ay,Az");
    w.fmt(SIDS, 3 + 8 + 1 + 7 * 4, "SIDS", "QBfffffff", "TimeUS,Ax,Mag,FSt,FSp,TFin,TC,TR,TFout");
    for (id, m) in [(b'F', 1e-6), (b'-', 0.0), (b'?', 1.0)] {
        w.msg(MULT, &[F::Q(0), F::Bs(id as i8), F::D(m)]);
    }
    w.msg(FMTU, &[F::Q(0), F::B(RATE), F::N("skk-kk-kk-oo--"), F::N("F?????????BB--")]);
    w.msg(FMTU, &[F::Q(0), F::B(SIDD), F::N("ss-zkkkooo"), F::N("F---------")]);
}

/// The flight as ArduCopter logs a System ID sweep of pitch: `SID_AXIS` 8 (rate) or 11
/// (mixer), at the flight's loop rate, every sample a RATE and a SIDD row.
pub fn sid_log(f: &Flight, sid_axis: u8, log_bitmask: f32) -> Vec<u8> {
    let (u, y, r, d) = f.fly_with_injection();
    let mut w = Writer::default();
    header(&mut w);
    for (k, v) in [
        ("SID_AXIS", sid_axis as f32),
        ("LOG_BITMASK", log_bitmask),
        ("SCHED_LOOP_RATE", f.rate_hz as f32),
        ("INS_GYRO_FILTER", f.gyro_hz as f32),
    ] {
        w.msg(PARM, &[F::Q(0), F::N(k), F::Fl(v)]);
    }
    let (amp, f0, f1, len) = f.chirp;
    w.msg(
        SIDS,
        &[
            F::Q(1000),
            F::B(sid_axis),
            F::Fl(amp as f32),
            F::Fl(f0 as f32),
            F::Fl(f1 as f32),
            F::Fl(0.0),
            F::Fl(0.0),
            F::Fl(len as f32),
            F::Fl(0.0),
        ],
    );
    rate_rows(&mut w, &u, &y, &r, |w, t_us, k| {
        // The waveform itself: normalised for a mixer sweep, deg/s for a rate sweep.
        let targ = if sid_axis >= 10 { d.v[k] } else { d.v[k] * (180.0 / std::f64::consts::PI) };
        w.msg(
            SIDD,
            &[
                F::Q(t_us),
                F::Fl(u.t[k] as f32),
                F::Fl(targ as f32),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
            ],
        );
    });
    w.buf
}

/// An ordinary flight of pitch as ArduCopter logs it: `PARM` (`params` and the loop's rate and
/// gyro filter) and a RATE row every loop, no System ID messages.
pub fn flight_log(f: &Flight, params: &[(&str, f32)]) -> Vec<u8> {
    let (u, y, r) = f.fly();
    let mut w = Writer::default();
    header(&mut w);
    let mut all =
        vec![("LOG_BITMASK", 176127.0), ("SCHED_LOOP_RATE", f.rate_hz as f32), ("INS_GYRO_FILTER", f.gyro_hz as f32)];
    all.extend_from_slice(params);
    for (k, v) in all {
        w.msg(PARM, &[F::Q(0), F::N(k), F::Fl(v)]);
    }
    rate_rows(&mut w, &u, &y, &r, |_, _, _| {});
    w.buf
}

/// A RATE row per sample of `u` (pitch: the rate target as the attitude loop publishes it,
/// held between its updates), then `after(w, time_us, k)`.
fn rate_rows(
    w: &mut Writer,
    u: &attune::ident::Series,
    y: &attune::ident::Series,
    r: &attune::ident::Series,
    mut after: impl FnMut(&mut Writer, u64, usize),
) {
    let deg = 180.0 / std::f64::consts::PI;
    let mut j = 0;
    for k in 0..u.t.len() {
        // The target published in this tick (its stamp a few µs after the gyro's) is this row's.
        while j + 1 < r.t.len() && r.t[j + 1] <= u.t[k] + 1e-4 {
            j += 1;
        }
        let t_us = ((u.t[k] + 1.0) * 1e6).round() as u64;
        let rdes = r.v[j] * deg;
        w.msg(
            RATE,
            &[
                F::Q(t_us),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(rdes as f32),
                F::Fl((y.v[k] * deg) as f32),
                F::Fl(u.v[k] as f32),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.0),
                F::Fl(0.5),
                F::Fl(0.0),
            ],
        );
        after(w, t_us, k);
    }
}
