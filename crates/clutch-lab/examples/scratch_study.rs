// Scratch: cargo run --release --example scratch_study -- SCENARIOS SEEDS CONFIG.json [DURATION]
use clutch_lab::observers::ObserverSpec;
use clutch_lab::study::{Study, StudyOptions, StudyScenario};
use clutch_observer::Config;
#[derive(serde::Deserialize)]
struct Named {
    name: String,
    #[serde(default)]
    config: Config<f64>,
}
#[derive(serde::Deserialize)]
struct File {
    observers: Vec<Named>,
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dur = args.get(4).map_or(150.0, |d| d.parse().unwrap());
    let scen: Vec<StudyScenario> = args[1].split(',').map(|n| StudyScenario::parse(n, dur).unwrap()).collect();
    let n: u64 = args[2].parse().unwrap();
    let f: File = serde_json::from_str(&std::fs::read_to_string(&args[3]).unwrap()).unwrap();
    let s = Study {
        scenarios: scen,
        seeds: (1..=n).collect(),
        observers: f.observers.into_iter().map(|n| ObserverSpec::new(n.name, n.config)).collect(),
    };
    let r = s.run(&StudyOptions::default(), &|d, t| eprint!("\r{d}/{t}")).unwrap();
    eprintln!(" {:.1} s", r.wall_s);
    for row in &r.summary {
        let k = |x: &Option<clutch_lab::study::Stat>| {
            x.map_or("-".into(), |s| format!("{:6.2}±{:4.2}", s.mean / 1e3, s.sd / 1e3))
        };
        let p = |x: &Option<clutch_lab::study::Stat>, d: usize| {
            x.map_or("-".into(), |s| format!("{:.d$}±{:.d$}", s.mean, s.sd))
        };
        println!(
            "{:<28} {:<14} max {} mean {} | th ({}, {}) D {}",
            row.scenario,
            row.observer,
            k(&row.max_true),
            k(&row.mean_true),
            p(&row.theta_hat_1, 2),
            p(&row.theta_hat_2, 2),
            p(&row.d_hat, 0)
        );
    }
    for t in &r.tracking {
        if t.feedback != "truth" {
            println!(
                "{} tracking rms {:.3} max {:.3} unstable {}",
                t.scenario,
                t.rms.unwrap().mean * 1e3,
                t.max.unwrap().mean * 1e3,
                t.unstable
            );
        }
    }
}
