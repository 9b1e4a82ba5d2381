//! A [`Calibration`] as a Markdown report ([`to_markdown`]) and as the observer
//! configuration the program and Python take as they are ([`observer_config`]).

use std::fmt::Write as _;

use clutch_model::Params;

use super::fit::Calibration;
use super::identifiability::Verdict;
use super::output_error::PressureUse;
use super::parameter::Parameter;

/// The calibration as the `--config` form of one configuration: `{"params": {..},
/// "theta0": [..], "d0": ..}`, the calibrated model as the observer's nominal one and its
/// load weights and damping as the initial estimates (an ECU starts from its stored
/// calibration). Fields not given keep the defaults of the configuration it is laid over
/// (`Config::default()` for the program's `--config`).
pub fn observer_config(c: &Calibration) -> serde_json::Value {
    let p = &c.params;
    serde_json::json!({
        "params": params_json(p),
        "theta0": p.theta,
        "d0": p.d,
    })
}

/// [`observer_config`] as pretty-printed JSON text, with a final newline.
pub fn observer_config_text(c: &Calibration) -> String {
    let mut text = serde_json::to_string_pretty(&observer_config(c)).unwrap_or_default();
    text.push('\n');
    text
}

fn params_json(p: &Params<f64>) -> serde_json::Value {
    // Params serialises every field; a calibration changes some of them.
    serde_json::to_value(p).unwrap_or(serde_json::Value::Null)
}

/// A value in the unit a report gives it.
fn shown(q: Parameter, v: f64) -> String {
    match q {
        Parameter::CSupp | Parameter::CEx | Parameter::CR => format!("{:.5e}", v),
        Parameter::KZ | Parameter::PS => format!("{:.4e}", v),
        Parameter::VA0 | Parameter::VB0 => format!("{:.4e}", v),
        _ => format!("{:.4}", v),
    }
}

fn verdict(v: &Verdict) -> String {
    match v {
        Verdict::Identifiable => "yes".to_owned(),
        Verdict::NotExcited => "no: the outputs do not change with it".to_owned(),
        Verdict::Flat { with } => {
            let names: Vec<&str> = with.iter().map(|q| q.name()).collect();
            format!("no: a flat direction of the cost with {}", names.join(", "))
        }
        Verdict::Uncertain { relative_error } => {
            format!("no: relative standard error {:.1} %", 100.0 * relative_error)
        }
    }
}

/// The calibration as a Markdown report: the estimates with their standard errors (and the
/// truth where the recordings are simulated), which are identifiable and why not, each
/// recording's fit, the correlation of the estimates, the directions of the cost and the
/// optimiser's run.
pub fn to_markdown(c: &Calibration, recordings: &[String]) -> String {
    let mut s = String::new();
    let compared = match c.pressure {
        PressureUse::WhereRecorded => "the position, and the chamber-A pressure where it was recorded",
        PressureUse::Required => "the position and the chamber-A pressure (--with-pressure)",
        PressureUse::Ignored => "the position alone (--position-only)",
    };
    let _ = writeln!(s, "# Calibration\n");
    let _ = writeln!(
        s,
        "Output error of the plant model (17) driven by the recorded duties against {compared}, scaled by the \
         sensor noise ({:.3} mm, {:.1} kPa); {} truth sub-steps per sample; Levenberg-Marquardt from the starting \
         model. Recordings: {}.\n",
        c.noise.position * 1e3,
        c.noise.pressure / 1e3,
        c.substeps,
        recordings.join(", ")
    );
    let with_truth = c.estimates.iter().any(|e| e.truth.is_some());
    let _ = writeln!(s, "## Estimates\n");
    if with_truth {
        let _ = writeln!(
            s,
            "| parameter | unit | start | estimate | standard error | truth | error vs truth | identifiable |"
        );
        let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---|");
    } else {
        let _ = writeln!(s, "| parameter | unit | start | estimate | standard error | identifiable |");
        let _ = writeln!(s, "|---|---|---:|---:|---:|---|");
    }
    for e in &c.estimates {
        let q = e.parameter;
        let se = format!("{} ({:.3} %)", shown(q, e.standard_error), 100.0 * e.relative_error);
        let _ = write!(s, "| {} | {} | {} | {} | {se} |", q.name(), q.unit(), shown(q, e.start), shown(q, e.value));
        if with_truth {
            match e.truth {
                Some(t) => {
                    let _ = write!(s, " {} | {:+.2} % |", shown(q, t), 100.0 * (e.value / t - 1.0));
                }
                None => {
                    let _ = write!(s, " | |");
                }
            }
        }
        let _ = writeln!(s, " {} |", verdict(&e.verdict));
    }
    let _ = writeln!(
        s,
        "\nStandard errors from the Jacobian at the optimum, {} ({} blocks); residual variance {:.3} (1 when \
         the residuals are the sensor noise alone). A parameter is identifiable when its relative standard \
         error is below {:.0} % and it lies in no flat direction of the cost.\n",
        if c.robust { "robust to residuals correlated within an engagement" } else { "for white residuals" },
        c.blocks,
        c.residual_variance,
        100.0 * c.max_relative_error
    );
    let _ = writeln!(s, "## Fit\n");
    let _ = writeln!(s, "| recording | samples | with pressure | vents | position RMS, start -> fit (µm) | pressure RMS, start -> fit (kPa) |");
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|");
    for f in &c.fits {
        let pressure = if f.pressure_rms.0.is_finite() {
            format!("{:.2} -> {:.2}", f.pressure_rms.0 / 1e3, f.pressure_rms.1 / 1e3)
        } else {
            "-".to_owned()
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1} -> {:.1} | {pressure} |",
            f.name,
            f.samples,
            f.pressure_samples,
            f.vents,
            f.position_rms.0 * 1e6,
            f.position_rms.1 * 1e6
        );
    }
    let _ = writeln!(s, "\n## Correlation of the estimates\n");
    let names: Vec<&str> = c.estimates.iter().map(|e| e.parameter.name()).collect();
    let _ = writeln!(s, "| | {} |", names.join(" | "));
    let _ = writeln!(s, "|---|{}", "---:|".repeat(names.len()));
    for (i, row) in c.correlation.iter().enumerate() {
        let cells: Vec<String> = row.iter().map(|r| format!("{r:+.2}")).collect();
        let _ = writeln!(s, "| {} | {} |", names[i], cells.join(" | "));
    }
    let _ = writeln!(s, "\n## Directions of the cost\n");
    let _ = writeln!(
        s,
        "Singular value of each direction of the scaled Jacobian over the largest (a direction near 0 is one the \
         recordings cannot determine), with its components:\n"
    );
    let _ = writeln!(s, "| relative singular value | {} |", names.join(" | "));
    let _ = writeln!(s, "|---:|{}", "---:|".repeat(names.len()));
    for d in &c.directions {
        let cells: Vec<String> = d.components.iter().map(|x| format!("{x:+.2}")).collect();
        let _ = writeln!(s, "| {:.2e} | {} |", d.relative_singular_value, cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\nOptimiser: {} accepted steps, {} simulations, stopped by the {} test; cost {:.6e} -> {:.6e}.",
        c.iterations,
        c.evaluations,
        match c.stop {
            super::levenberg_marquardt::Stop::Cost => "cost",
            super::levenberg_marquardt::Stop::Step => "step",
            super::levenberg_marquardt::Stop::Gradient => "gradient",
            super::levenberg_marquardt::Stop::Resolution => "resolution",
        },
        c.cost.0,
        c.cost.1
    );
    if c.starts.len() > 1 {
        let _ = writeln!(s, "\n## Starts\n");
        let _ = writeln!(
            s,
            "The fit from {} starting points, the starting model first; the one of lowest cost is kept. A start \
             that ends elsewhere at a higher cost found a local minimum.\n",
            c.starts.len()
        );
        let _ = writeln!(s, "| start | {} | cost at its minimum | kept |", names.join(" | "));
        let _ = writeln!(s, "|---:|{}---:|---|", "---:|".repeat(names.len()));
        for (k, st) in c.starts.iter().enumerate() {
            let from: Vec<String> = c.estimates.iter().zip(&st.start).map(|(e, v)| shown(e.parameter, *v)).collect();
            let outcome = match &st.outcome {
                Ok(cost) => format!("{cost:.6e}"),
                Err(why) => format!("failed: {}", why.replace('|', "/")),
            };
            let _ =
                writeln!(s, "| {} | {} | {outcome} | {} |", k + 1, from.join(" | "), if st.kept { "yes" } else { "" });
        }
    }
    s
}
