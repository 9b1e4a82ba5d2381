//! Studies through `clutch_lab::study`: a grid of scenarios x seeds x observers on all
//! cores, the GIL released.

use std::path::PathBuf;

use clutch_lab::study::{Study, StudyOptions, StudyScenario};
use pyo3::prelude::*;

use crate::config::Observers;
use crate::errors::study_error;
use crate::scenario::Scenario;

/// A scenario of a study: a name for `Scenario.parse`-style specs (`"realistic"`,
/// `"clean+pwm"`), or a `(name, Scenario)` pair.
#[derive(Debug, FromPyObject)]
pub enum ScenarioArg {
    /// A name with modifiers.
    Name(String),
    /// A named scenario object (a reference to the Python object: it is cloned once used).
    Named((String, Py<Scenario>)),
}

/// Run a study (`clutch_lab::study`): every scenario with every seed, each run feeding all
/// `observers` (pairs of a name and a `Config`) the same samples, on `threads` worker
/// threads (default: every core), the GIL released. `duration` (s) applies to scenarios
/// given by name. With `record_dir`, each run's recording is written there (in `encoding`). Returns the
/// results as JSON text and as Markdown tables.
#[pyfunction]
#[pyo3(signature = (scenarios, seeds, observers, duration = 150.0, threads = None, record_dir = None, encoding = "protobuf"))]
#[allow(clippy::too_many_arguments)]
pub fn study(
    py: Python<'_>,
    scenarios: Vec<ScenarioArg>,
    seeds: Vec<u64>,
    observers: Observers,
    duration: f64,
    threads: Option<usize>,
    record_dir: Option<PathBuf>,
    encoding: &str,
) -> PyResult<(String, String)> {
    let encoding = crate::recording::encoding_of(encoding)?;
    let mut specs = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        specs.push(match s {
            ScenarioArg::Name(name) => StudyScenario::parse(&name, duration).map_err(|e| study_error(&e))?,
            ScenarioArg::Named((name, sc)) => StudyScenario { name, scenario: sc.get().0.clone() },
        });
    }
    let study = Study { scenarios: specs, seeds, observers: observers.specs() };
    let options = StudyOptions { threads, record_dir, encoding };
    let result = py.detach(|| study.run(&options, &|_, _| {})).map_err(|e| study_error(&e))?;
    Ok((result.to_json(), result.to_markdown()))
}
