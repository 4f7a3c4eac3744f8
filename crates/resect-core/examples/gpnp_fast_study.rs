use resect_core::gpnp::{auto_fast, solve_gpnp, Frame, GpnpMethod, GpnpOptions};
use resect_core::pnp::Stat;
use resect_core::pose::rotation_angle;
use resect_core::sim::chen_chang_scene;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let count: u64 = args.get(1).map_or(300, |a| a.parse().unwrap());
    for s_deg in [0.0, 0.5, 1.0, 2.0, 5.0] {
        for n in [4usize, 5, 6, 8, 10, 20, 50] {
            let (mut fast, mut wrong_acc, mut wrong_raw) = (0, 0, 0);
            let mut wrong_sig: Vec<f64> = Vec::new();
            let mut right_sig: Vec<f64> = Vec::new();
            for k in 0..count {
                let s =
                    chen_chang_scene(n, 50.0, s_deg, (10.0, 500.0), 500_000 + 1000 * n as u64 + k)
                        .unwrap();
                let full_opts = GpnpOptions {
                    noise_sigma: Some(1e-100),
                    ..GpnpOptions::default()
                };
                let full = &solve_gpnp(&s.object_points, &s.rays, GpnpMethod::Auto, &full_opts)
                    .unwrap()[0];
                let full_cost = AngularRays::new(&s.object_points, &s.rays).cost(&full.pose);
                let got = &solve_gpnp(
                    &s.object_points,
                    &s.rays,
                    GpnpMethod::Auto,
                    &GpnpOptions::default(),
                )
                .unwrap()[0];
                let is_fast = got
                    .stats
                    .iter()
                    .any(|(k, v)| *k == "path" && matches!(v, Stat::Text(t) if t == "fast"));
                let cost = AngularRays::new(&s.object_points, &s.rays).cost(&got.pose);
                if is_fast {
                    fast += 1;
                    if cost > full_cost * (1.0 + 1e-6) + 1e-15
                        && rotation_angle(&got.pose.rotation, &full.pose.rotation) > 1e-6
                    {
                        wrong_acc += 1;
                        eprintln!("WRONG accepted S={s_deg} n={n} k={k}: cost {cost:e} vs full {full_cost:e}");
                    }
                }
                // the raw fast answer, whatever the test
                let frame = Frame::new(&s.object_points, &s.rays).unwrap();
                let (xs, nr) = (frame.points(&s.object_points), frame.rays(&s.rays));
                let fast = auto_fast::FastPath::new(&xs, &nr);
                let first = fast.first_minima(&Default::default());
                let best = first.first().map(|m| (m.cost, m.pose));
                let dof = (2 * n - 6) as f64;
                match best {
                    Some((c, p)) => {
                        let sig = (2.0 * c / dof).sqrt();
                        let fp = frame.to_original(&p);
                        if c > full_cost * (1.0 + 1e-6) + 1e-15
                            && rotation_angle(&fp.rotation, &full.pose.rotation) > 1e-6
                        {
                            wrong_raw += 1;
                            wrong_sig.push(sig);
                        } else {
                            right_sig.push(sig);
                        }
                    }
                    None => wrong_raw += 1,
                }
            }
            wrong_sig.sort_by(f64::total_cmp);
            right_sig.sort_by(f64::total_cmp);
            let q = |v: &[f64], f: f64| {
                if v.is_empty() {
                    f64::NAN
                } else {
                    v[((v.len() - 1) as f64 * f) as usize]
                }
            };
            println!(
                "S={s_deg} n={n:>2}: fast {fast}/{count}, wrong accepted {wrong_acc}, raw wrong {wrong_raw}; sigma_hat right median {:.2e} p99 {:.2e}; wrong min {:.2e} median {:.2e}",
                q(&right_sig, 0.5), q(&right_sig, 0.99), q(&wrong_sig, 0.0), q(&wrong_sig, 0.5)
            );
        }
    }
}
