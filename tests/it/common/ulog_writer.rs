//! A test-only ULog writer (the format as PX4 documents it, docs.px4.io "ULog File Format";
//! summarised in docs/ulog.md §2): header, flag bits, formats, subscriptions, data, dropouts.

/// One topic: its name, its fields (`(type, name)`, `float` or `uint64_t` or `uint8_t[N]`
/// padding), and samples (values in field order, padding skipped).
pub struct Topic {
    pub name: String,
    pub fields: Vec<(String, String)>,
    pub samples: Vec<Vec<f64>>,
}

fn msg(out: &mut Vec<u8>, kind: u8, payload: &[u8]) {
    out.extend((payload.len() as u16).to_le_bytes());
    out.push(kind);
    out.extend(payload);
}

/// The bytes of a ULog file with `topics` (messages interleaved by their first field, the
/// timestamp), a `dropout_ms` dropout after the first data message when non-zero, and the
/// parameters `params` (float).
pub fn write(topics: &[Topic], params: &[(&str, f32)], dropout_ms: u16) -> Vec<u8> {
    let mut out = b"ULog\x01\x12\x35".to_vec();
    out.push(1);
    out.extend(0u64.to_le_bytes());
    msg(&mut out, b'B', &[0u8; 40]);
    for t in topics {
        let body: Vec<String> = t.fields.iter().map(|(ty, n)| format!("{ty} {n};")).collect();
        msg(&mut out, b'F', format!("{}:{}", t.name, body.concat()).as_bytes());
    }
    for (name, v) in params {
        let key = format!("float {name}");
        let mut p = vec![key.len() as u8];
        p.extend(key.as_bytes());
        p.extend(v.to_le_bytes());
        msg(&mut out, b'P', &p);
    }
    for (id, t) in topics.iter().enumerate() {
        let mut p = vec![0u8];
        p.extend((id as u16).to_le_bytes());
        p.extend(t.name.as_bytes());
        msg(&mut out, b'A', &p);
    }
    // Interleave by timestamp.
    let mut events: Vec<(f64, usize, usize)> = Vec::new();
    for (id, t) in topics.iter().enumerate() {
        for (k, s) in t.samples.iter().enumerate() {
            events.push((s[0], id, k));
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (n, (_, id, k)) in events.into_iter().enumerate() {
        let t = &topics[id];
        let mut p = (id as u16).to_le_bytes().to_vec();
        let mut vals = t.samples[k].iter();
        let last_pad = t.fields.last().is_some_and(|f| f.1.starts_with("_padding"));
        for (i, (ty, name)) in t.fields.iter().enumerate() {
            if name.starts_with("_padding") {
                // A trailing padding field is not written in D messages.
                if !(last_pad && i + 1 == t.fields.len()) {
                    let nbytes: usize = ty.trim_start_matches("uint8_t[").trim_end_matches(']').parse().unwrap();
                    p.extend(std::iter::repeat_n(0u8, nbytes));
                }
                continue;
            }
            let v = *vals.next().expect("a value per field");
            match ty.as_str() {
                "uint64_t" => p.extend((v as u64).to_le_bytes()),
                "float" => p.extend((v as f32).to_le_bytes()),
                "bool" | "uint8_t" => p.push(v as u8),
                other if other.starts_with("float[") => {
                    let n: usize = other.trim_start_matches("float[").trim_end_matches(']').parse().unwrap();
                    p.extend((v as f32).to_le_bytes());
                    for _ in 1..n {
                        p.extend((*vals.next().expect("array values") as f32).to_le_bytes());
                    }
                }
                other => panic!("type {other} not supported by the test writer"),
            }
        }
        msg(&mut out, b'D', &p);
        if n == 0 && dropout_ms > 0 {
            msg(&mut out, b'O', &dropout_ms.to_le_bytes());
        }
    }
    out
}

/// A PX4-like log of one flown axis (index `axis`): `vehicle_torque_setpoint`,
/// `vehicle_angular_velocity` (both stamped at the gyro sample) and `vehicle_rates_setpoint`.
pub fn px4_log(
    axis: usize,
    u: &attune::ident::Series,
    y: &attune::ident::Series,
    r: &attune::ident::Series,
) -> Vec<u8> {
    px4_log_with_params(axis, u, y, r, &[])
}

/// [`px4_log`] with further parameters (the vehicle's gains and filters).
pub fn px4_log_with_params(
    axis: usize,
    u: &attune::ident::Series,
    y: &attune::ident::Series,
    r: &attune::ident::Series,
    params: &[(&str, f32)],
) -> Vec<u8> {
    let us = |t: f64| (t * 1e6).round().max(0.0);
    let vec3 = |v: f64| {
        let mut x = [0.0; 3];
        x[axis] = v;
        x
    };
    let xyz = |s: &attune::ident::Series| -> Vec<Vec<f64>> {
        s.t.iter()
            .zip(&s.v)
            .map(|(&t, &v)| {
                let x = vec3(v);
                vec![us(t) + 150.0, us(t), x[0], x[1], x[2]]
            })
            .collect()
    };
    let f3 = || {
        vec![
            ("uint64_t".to_string(), "timestamp".to_string()),
            ("uint64_t".into(), "timestamp_sample".into()),
            ("float[3]".into(), "xyz".into()),
            ("uint8_t[4]".into(), "_padding0".into()),
        ]
    };
    let rates: Vec<Vec<f64>> =
        r.t.iter()
            .zip(&r.v)
            .map(|(&t, &v)| {
                let x = vec3(v);
                vec![us(t), x[0], x[1], x[2], 0.0]
            })
            .collect();
    let topics = [
        Topic { name: "vehicle_torque_setpoint".into(), fields: f3(), samples: xyz(u) },
        Topic { name: "vehicle_angular_velocity".into(), fields: f3(), samples: xyz(y) },
        Topic {
            name: "vehicle_rates_setpoint".into(),
            fields: vec![
                ("uint64_t".into(), "timestamp".into()),
                ("float".into(), "roll".into()),
                ("float".into(), "pitch".into()),
                ("float".into(), "yaw".into()),
                ("float".into(), "thrust".into()),
            ],
            samples: rates,
        },
    ];
    let mut all: Vec<(&str, f32)> = [("SDLOG_PROFILE", 25.0), ("IMU_GYRO_RATEMAX", 1000.0)]
        .into_iter()
        .filter(|(n, _)| !params.iter().any(|(m, _)| m == n))
        .collect();
    all.extend_from_slice(params);
    write(&topics, &all, 0)
}
