//! Sweeps through the library: expansion order and seeds on real scenarios, determinism
//! across thread counts, the executor against `ppc_sim::simulate`, every kind of bad input
//! (reported before anything runs), failing runs as rows, and cancellation.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use ppc_sim::{Config, Source};
use ppc_sweep::{
    ExecOptions, Mode, RunOptions, RunRecord, Sweep, SweepError, Trajectory, check_out_dir,
    derive_seed, execute, execute_map, run_one,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn delay1() -> String {
    repo()
        .join("scenarios/paper/delay1.toml")
        .display()
        .to_string()
}

/// A sweep over the Delay-1 scenario: `body` follows `base = ...`.
fn sweep(body: &str) -> Result<Sweep, SweepError> {
    sweep_forced(body, false)
}

fn sweep_forced(body: &str, force: bool) -> Result<Sweep, SweepError> {
    let text = format!("base = \"{}\"\n{body}", delay1());
    Sweep::from_text(&text, Path::new("test-sweep.toml"), force)
}

fn short_config(sets: &[&str]) -> Config {
    let mut o = vec!["sim.t_end=0.5".to_string()];
    o.extend(sets.iter().map(|s| s.to_string()));
    Config::load(&Source::builtin().with_overrides(&o)).unwrap()
}

fn opts(jobs: usize) -> RunOptions {
    RunOptions {
        exec: ExecOptions {
            jobs,
            ..ExecOptions::default()
        },
        save_runs: false,
        force: false,
    }
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(csv.as_bytes());
    r.records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect()
}

// ---------------------------------------------------------------- expansion

#[test]
fn grid_expands_row_major_with_seeds_innermost_into_configs() {
    let s = sweep(
        r#"
seeds = 2
seed = 11
set = ["sim.t_end=0.5", "noise.position_std=1e-3"]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [2.5, 0.25]]
[[axis]]
key = "sim.control_period"
values = [0.0001, 0.0002, 0.0003]
"#,
    )
    .unwrap();
    assert_eq!(s.len(), 12);
    let mut i = 0;
    for k in [2.0, 2.5] {
        for every in [1, 2, 3] {
            for seed in 0..2 {
                let c = &s.configs[i];
                assert_eq!(c.scenario().controller.k_position, vec![k, 0.25], "run {i}");
                // control_period = every * dt, dt = 1e-4.
                assert_eq!(c.control_every(), every, "run {i}");
                assert_eq!(c.noise().seed, derive_seed(11, seed), "run {i}");
                assert_eq!(c.t_end(), 0.5);
                assert_eq!(s.runs[i].index, i);
                i += 1;
            }
        }
    }
    // Seeds depend on the seed index only: the same in every combination.
    assert_eq!(s.configs[0].noise().seed, s.configs[10].noise().seed);
    assert_ne!(s.configs[0].noise().seed, s.configs[1].noise().seed);
}

#[test]
fn zip_takes_values_together_with_seeds_innermost() {
    let s = sweep(
        r#"
mode = "zip"
seeds = 2
set = ["sim.t_end=0.5"]
[[axis]]
key = "delay.state.offset"
values = [0.002, 0.004, 0.006]
[[axis]]
key = "delay.input.offset"
values = [0.001, 0.003, 0.005]
"#,
    )
    .unwrap();
    assert_eq!(s.file.mode, Mode::Zip);
    assert_eq!(s.len(), 6);
    let got: Vec<(f64, f64, u64)> = s
        .configs
        .iter()
        .map(|c| {
            (
                c.scenario().delay.state.offset.unwrap(),
                c.scenario().delay.input.offset.unwrap(),
                c.noise().seed,
            )
        })
        .collect();
    let (s0, s1) = (derive_seed(0, 0), derive_seed(0, 1));
    assert_eq!(
        got,
        vec![
            (0.002, 0.001, s0),
            (0.002, 0.001, s1),
            (0.004, 0.003, s0),
            (0.004, 0.003, s1),
            (0.006, 0.005, s0),
            (0.006, 0.005, s1),
        ]
    );
}

#[test]
fn one_seed_leaves_the_scenario_seed_alone() {
    let s = sweep(
        r#"
set = ["sim.t_end=0.5", "noise.seed=5"]
[[axis]]
key = "controller.k_velocity"
values = [[25.0, 10.0], [30.0, 10.0]]
"#,
    )
    .unwrap();
    assert!(s.configs.iter().all(|c| c.noise().seed == 5));
    assert!(s.runs.iter().all(|r| r.seed.is_none()));
    let csv = s.results_csv(&vec![None; 2]).unwrap();
    assert_eq!(
        csv,
        "run,controller.k_velocity,seed,status,violation_t,violation_joint,violation_stage,message,\
rmse_1,max_abs_error_1,max_error_over_bound_1,bound_exceeded_at_1,final_abs_error_1,observer_rmse_1,max_abs_torque_1,max_abs_command_1,\
rmse_2,max_abs_error_2,max_error_over_bound_2,bound_exceeded_at_2,final_abs_error_2,observer_rmse_2,max_abs_torque_2,max_abs_command_2,\
until_violation_t,until_violation_by,\
rmse_until_violation_1,max_abs_error_until_violation_1,max_error_over_bound_until_violation_1,observer_rmse_until_violation_1,max_abs_torque_until_violation_1,max_abs_command_until_violation_1,\
rmse_until_violation_2,max_abs_error_until_violation_2,max_error_over_bound_until_violation_2,observer_rmse_until_violation_2,max_abs_torque_until_violation_2,max_abs_command_until_violation_2\n"
    );
}

#[test]
fn ranges_with_step_and_count_include_stop() {
    let s = sweep(
        r#"
set = ["sim.t_end=0.5"]
[[axis]]
key = "sim.control_period"
range = { start = 0.001, stop = 0.01, step = 0.001 }
"#,
    )
    .unwrap();
    // Exactly ten values, 1 ms apart (dt = 0.1 ms): every 10, 20, ..., 100 plant steps.
    let got: Vec<u64> = s.configs.iter().map(|c| c.control_every()).collect();
    assert_eq!(got, (1..=10).map(|i| 10 * i).collect::<Vec<u64>>());
    assert_eq!(s.runs[2].overrides, vec!["sim.control_period=0.003"]);
    assert_eq!(s.runs[8].overrides, vec!["sim.control_period=0.009"]);
    assert_eq!(s.axes[0].values.last(), Some(&toml::Value::Float(0.01)));
    let s = sweep(
        r#"
set = ["sim.t_end=0.5"]
[[axis]]
key = "controller.position_funnel.end"
range = { start = 0.05, stop = 0.1, count = 6 }
"#,
    )
    .unwrap();
    let got: Vec<String> = s.runs.iter().map(|r| r.overrides[0].clone()).collect();
    assert_eq!(
        got,
        [0.05, 0.06, 0.07, 0.08, 0.09, 0.1].map(|x| format!("controller.position_funnel.end={x}"))
    );
    // Integer ranges stay integers (an integer key would refuse 2.0).
    let s = sweep(
        r#"
set = ["sim.t_end=0.5"]
[[axis]]
key = "sim.record_every"
range = { start = 1, stop = 7, step = 3 }
"#,
    )
    .unwrap();
    let got: Vec<u64> = s
        .configs
        .iter()
        .map(|c| c.scenario().sim.record_every)
        .collect();
    assert_eq!(got, vec![1, 4, 7]);
}

#[test]
fn the_example_sweeps_validate() {
    for (name, runs) in [("k11", 15), ("sampling", 10), ("delays", 4)] {
        let path = repo().join(format!("scenarios/sweeps/{name}.toml"));
        let s = Sweep::load(&path, false).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.len(), runs, "{name}");
        assert_eq!(s.name, name);
        assert!(s.warnings.is_empty(), "{name}: {:?}", s.warnings);
    }
}

// ---------------------------------------------------------------- execution

#[test]
fn execute_matches_simulate_in_input_order() {
    let configs: Vec<Config> = ["[2.0, 0.25]", "[3.0, 0.25]", "[2.0, 0.5]"]
        .iter()
        .map(|k| short_config(&[&format!("controller.k_position={k}")]))
        .collect();
    let out = execute(
        &configs,
        &ExecOptions {
            jobs: 2,
            ..ExecOptions::default()
        },
    );
    assert_eq!(out.len(), 3);
    for (cfg, r) in configs.iter().zip(&out) {
        let got = r.as_ref().unwrap().as_ref().unwrap();
        let want = ppc_sim::simulate(cfg).unwrap();
        assert_eq!(got.metrics, want.metrics);
        assert_eq!(got.outcome, want.outcome);
        assert_eq!(
            ppc_sim::trajectory_csv(&got.recorder),
            ppc_sim::trajectory_csv(&want.recorder)
        );
    }
    // Different gains, different results: the order is really the input order.
    let m0 = &out[0].as_ref().unwrap().as_ref().unwrap().metrics;
    let m1 = &out[1].as_ref().unwrap().as_ref().unwrap().metrics;
    assert_ne!(m0.joints[0].rmse, m1.joints[0].rmse);
}

#[test]
fn ends_only_recording_keeps_the_metrics() {
    let cfg = short_config(&[]);
    let full = run_one(&cfg, Trajectory::Keep, None).unwrap().unwrap();
    let ends = run_one(&cfg, Trajectory::EndsOnly, None).unwrap().unwrap();
    assert_eq!(full.metrics, ends.metrics);
    assert_eq!(ends.recorder.rows(), 2);
    assert_eq!(full.recorder.rows(), 501);
}

#[test]
fn results_csv_is_byte_identical_for_one_and_two_jobs() {
    let s = sweep(
        r#"
seeds = 2
seed = 3
set = ["sim.t_end=0.5", "noise.position_std=1e-3", "noise.velocity_std=1e-3"]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [2.2, 0.25], [2.5, 0.25]]
"#,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut csvs = Vec::new();
    for jobs in [1, 2] {
        let out = dir.path().join(format!("jobs{jobs}"));
        let report = s.run(&out, &opts(jobs)).unwrap();
        assert_eq!(report.counts.finished, 6);
        assert_eq!(report.counts.completed, 6);
        csvs.push(std::fs::read(out.join("results.csv")).unwrap());
    }
    assert_eq!(csvs[0], csvs[1]);
    let text = String::from_utf8(csvs.remove(0)).unwrap();
    let r = rows(&text);
    assert_eq!(r.len(), 7);
    // Noise makes the seeds of a combination differ.
    let rmse = r[0].iter().position(|c| c == "rmse_1").unwrap();
    assert_ne!(r[1][rmse], r[2][rmse]);
    assert_eq!(r[1][1], "[2.0, 0.25]");
    assert_eq!(r[1][2], derive_seed(3, 0).to_string());
}

#[test]
fn a_run_that_leaves_the_funnel_is_a_row_with_its_status() {
    let s = sweep(
        r#"
set = ["sim.t_end=1.5"]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [20.0, 2.5]]
"#,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report = s.run(dir.path(), &opts(2)).unwrap();
    assert_eq!(report.counts.completed, 1);
    assert_eq!(report.counts.funnel_violated, 1);
    let r = rows(&std::fs::read_to_string(dir.path().join("results.csv")).unwrap());
    let col = |name: &str| r[0].iter().position(|c| c == name).unwrap();
    assert_eq!(r.len(), 3);
    assert_eq!(r[1][col("status")], "completed");
    assert_eq!(r[1][col("violation_t")], "");
    assert_eq!(r[2][col("run")], "1");
    assert_eq!(r[2][col("controller.k_position")], "[20.0, 2.5]");
    assert_eq!(r[2][col("status")], "funnel_violated");
    let t: f64 = r[2][col("violation_t")].parse().unwrap();
    assert!((0.9..1.05).contains(&t), "left the funnel at {t}");
    assert!(["1", "2"].contains(&r[2][col("violation_joint")].as_str()));
    assert!(["position", "velocity"].contains(&r[2][col("violation_stage")].as_str()));
    // Its metrics still cover the ticks up to the stop.
    assert!(r[2][col("rmse_1")].parse::<f64>().unwrap() > 0.0);
    // The metrics up to its first violation: that run's (it stopped there), none for the
    // run that stayed inside.
    assert_eq!(r[2][col("until_violation_t")], r[2][col("violation_t")]);
    assert_eq!(r[2][col("until_violation_by")], "controller");
    for name in ["rmse", "max_error_over_bound", "max_abs_command"] {
        for j in [1, 2] {
            let (a, b) = (format!("{name}_{j}"), format!("{name}_until_violation_{j}"));
            assert_eq!(r[2][col(&a)], r[2][col(&b)], "{b}");
            assert_eq!(r[1][col(&b)], "", "{b}");
        }
    }
    assert_eq!(r[1][col("until_violation_by")], "");
}

#[test]
fn a_run_that_cannot_be_built_is_an_error_row() {
    let s = sweep("set = [\"sim.t_end=0.5\"]\nseeds = 1\n").unwrap();
    let records: Vec<RunRecord> = vec![Some(Err("boom".into()))];
    let r = rows(&s.results_csv(&records).unwrap());
    assert_eq!(r.len(), 2);
    assert_eq!(&r[0][..3], ["run", "seed", "status"]);
    assert_eq!(r[1][2], "error");
    // The message says why; every metric cell is empty.
    let message = r[0].iter().position(|c| c == "message").unwrap();
    assert_eq!(r[1][message], "boom");
    assert!(
        r[1][3..]
            .iter()
            .enumerate()
            .all(|(j, c)| j + 3 == message || c.is_empty())
    );
    assert_eq!(r[1].len(), r[0].len());
}

#[test]
fn save_runs_writes_each_run_and_the_resolved_sweep_reruns() {
    let s = sweep(
        r#"
name = "saved"
set = ["sim.t_end=0.2"]
[[axis]]
key = "sim.control_period"
range = { start = 0.0001, stop = 0.0002, step = 0.0001 }
"#,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report = s
        .run(
            dir.path(),
            &RunOptions {
                save_runs: true,
                ..opts(2)
            },
        )
        .unwrap();
    assert!(report.save_errors.is_empty());
    for i in 0..2 {
        let d = dir.path().join(format!("runs/000{i}"));
        for f in ["metrics.json", "trajectory.csv", "scenario.toml"] {
            assert!(d.join(f).is_file(), "{}", d.join(f).display());
        }
        let traj = std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
        assert_eq!(
            traj.lines().count(),
            1 + 201,
            "every 10th of 2000 steps and the header"
        );
    }
    // The resolved sweep.toml is itself a sweep file that gives the same runs.
    let resolved = dir.path().join("sweep.toml");
    let again = Sweep::load(&resolved, false).unwrap();
    assert_eq!(again.name, "saved");
    assert_eq!(again.runs, s.runs);
    assert_eq!(
        again.results_csv(&report.records).unwrap(),
        s.results_csv(&report.records).unwrap()
    );
    // The directory now holds only a sweep's outputs: it may be written again.
    check_out_dir(dir.path(), false).unwrap();
}

// ---------------------------------------------------------------- cancellation

#[test]
fn cancel_before_the_start_runs_nothing() {
    let s = sweep("set = [\"sim.t_end=0.5\"]\nseeds = 3\n").unwrap();
    let cancel = Arc::new(AtomicBool::new(true));
    let dir = tempfile::tempdir().unwrap();
    let report = s
        .run(
            dir.path(),
            &RunOptions {
                exec: ExecOptions {
                    jobs: 2,
                    cancel: Some(cancel),
                    ..ExecOptions::default()
                },
                save_runs: false,
                force: false,
            },
        )
        .unwrap();
    assert_eq!(report.counts.finished, 0);
    assert!(report.counts.interrupted());
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    assert_eq!(rows(&csv).len(), 1, "a valid file with the header only");
}

#[test]
fn cancel_during_a_sweep_keeps_the_finished_runs_in_order() {
    let s = sweep(
        r#"
set = ["sim.t_end=0.3"]
[[axis]]
key = "controller.k_velocity"
values = [[25.0, 10.0], [26.0, 10.0], [27.0, 10.0], [28.0, 10.0], [29.0, 10.0], [30.0, 10.0]]
"#,
    )
    .unwrap();
    let cancel = Arc::new(AtomicBool::new(false));
    let done = AtomicUsize::new(0);
    let options = ExecOptions {
        jobs: 1,
        cancel: Some(cancel.clone()),
        ..ExecOptions::default()
    };
    // One thread runs in order; the third run to finish raises the flag.
    let records: Vec<RunRecord> =
        execute_map(&s.configs, &options, Trajectory::EndsOnly, |_, _, run| {
            if done.fetch_add(1, Ordering::SeqCst) + 1 == 3 {
                cancel.store(true, Ordering::SeqCst);
            }
            Ok(run.metrics)
        });
    let finished: Vec<usize> = records
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().map(|_| i))
        .collect();
    assert_eq!(finished, vec![0, 1, 2]);
    let r = rows(&s.results_csv(&records).unwrap());
    let runs: Vec<&str> = r[1..].iter().map(|row| row[0].as_str()).collect();
    assert_eq!(runs, vec!["0", "1", "2"]);
    assert_eq!(r[3][1], "[27.0, 10.0]");
}

#[test]
fn a_running_run_stops_at_its_next_check() {
    // 10 000 ticks: the flag, already set, is seen at tick 4096.
    let cfg = short_config(&["sim.t_end=1.0"]);
    let cancel = AtomicBool::new(true);
    assert!(run_one(&cfg, Trajectory::EndsOnly, Some(&cancel)).is_none());
    // A run shorter than one check interval finishes anyway.
    let cfg = short_config(&["sim.t_end=0.3"]);
    assert!(run_one(&cfg, Trajectory::EndsOnly, Some(&cancel)).is_some());
}

#[test]
fn cancel_from_another_thread_stops_runs_in_flight() {
    // Two 100 s runs (10^6 ticks each, seconds of work): the flag, raised soon after the
    // start, stops both long before their end.
    let cfg = short_config(&["sim.t_end=100", "sim.record_every=1000"]);
    let configs = vec![cfg.clone(), cfg];
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(50));
        flag.store(true, Ordering::SeqCst);
    });
    let out = execute(
        &configs,
        &ExecOptions {
            jobs: 2,
            cancel: Some(cancel),
            progress: Some("test".into()),
        },
    );
    raiser.join().unwrap();
    assert_eq!(out.len(), 2);
    assert!(out.iter().all(Option::is_none));
}

// ---------------------------------------------------------------- bad input

fn err(body: &str) -> String {
    sweep(body).unwrap_err().to_string()
}

#[test]
fn unknown_axis_key_is_named_with_the_closest_valid_one() {
    let e =
        sweep("[[axis]]\nkey = \"controller.k_postion\"\nvalues = [[2.0, 0.25]]\n").unwrap_err();
    assert!(
        matches!(
            e,
            SweepError::Axis {
                axis: 1,
                value: None,
                ..
            }
        ),
        "{e:?}"
    );
    let m = e.to_string();
    assert!(m.contains("test-sweep.toml"), "{m}");
    assert!(m.contains("axis 1"), "{m}");
    assert!(m.contains("controller.k_postion"), "{m}");
    assert!(m.contains("did you mean `k_position`"), "{m}");
    assert!(m.contains("set by axis 1"), "{m}");
    // A key below a value.
    let m = err("[[axis]]\nkey = \"sim.dt.x\"\nvalues = [1]\n");
    assert!(m.contains("`sim.dt` is a value"), "{m}");
}

#[test]
fn empty_or_missing_values_are_refused() {
    let m = err("[[axis]]\nkey = \"sim.dt\"\nvalues = []\n");
    assert!(m.contains("axis 1") && m.contains("empty"), "{m}");
    let m = err("[[axis]]\nkey = \"sim.dt\"\n");
    assert!(m.contains("has no values"), "{m}");
    let m = err(
        "[[axis]]\nkey = \"sim.dt\"\nvalues = [1e-4]\nrange = { start = 1, stop = 2, step = 1 }\n",
    );
    assert!(m.contains("both values and range"), "{m}");
    let m = err("[[axis]]\nkey = \"sim.dt\"\nrange = { start = 1e-4, stop = 2e-4, step = 0 }\n");
    assert!(m.contains("range.step") && m.contains("> 0"), "{m}");
    let m = err("[[axis]]\nkey = \"sim.dt\"\nrange = { start = 2e-4, stop = 1e-4, step = 1e-4 }\n");
    assert!(m.contains("range.stop") && m.contains("below start"), "{m}");
    let m = err("[[axis]]\nkey = \"sim.dt\"\nrange = { start = 1e-4, stop = 2e-4, count = 0 }\n");
    assert!(m.contains("range.count") && m.contains(">= 1"), "{m}");
}

#[test]
fn a_value_of_the_wrong_type_is_named() {
    let e = sweep("[[axis]]\nkey = \"sim.dt\"\nvalues = [1e-4, \"fast\"]\n").unwrap_err();
    match &e {
        SweepError::Axis {
            axis, key, value, ..
        } => {
            assert_eq!((*axis, key.as_str()), (1, "sim.dt"));
            assert_eq!(value.as_deref(), Some("\"fast\""));
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("invalid type"), "{e}");
    let m = err("[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, true]]\n");
    assert!(m.contains("controller.k_position[2]"), "{m}");
}

#[test]
fn zip_axes_of_different_lengths_are_refused() {
    let m = err(
        "mode = \"zip\"\n[[axis]]\nkey = \"sim.dt\"\nvalues = [1e-4, 2e-4]\n[[axis]]\nkey = \"sim.t_end\"\nvalues = [1.0]\n",
    );
    assert!(m.contains("axis 2") && m.contains("sim.t_end"), "{m}");
    assert!(m.contains("same number of values"), "{m}");
}

#[test]
fn too_many_runs_need_force() {
    let body = "seeds = 2\nset = [\"sim.t_end=0.1\"]\n[[axis]]\nkey = \"sim.t_end\"\nrange = { start = 1, stop = 5001, step = 1 }\n";
    let e = sweep(body).unwrap_err();
    assert!(
        matches!(
            e,
            SweepError::TooManyRuns {
                runs: ppc_sweep::RunCount(Some(10002)),
                limit: 10_000,
                forced: false,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("--force"), "{e}");
    // At the limit: fine.
    let s = sweep_forced("seeds = 10000\nset = [\"sim.t_end=0.1\"]\n", false).unwrap();
    assert_eq!(s.len(), 10_000);
    // Past it with force: fine.
    let s = sweep_forced("seeds = 10001\nset = [\"sim.t_end=0.1\"]\n", true).unwrap();
    assert_eq!(s.len(), 10_001);
}

#[test]
fn run_counts_are_exact_and_bounded_even_with_force() {
    // Five axes of 65,536 values: 65536^5 = 2^80 runs, reported exactly, refused even forced,
    // before any value of a run is built.
    let axis = "[[axis]]\nkey = \"KEY\"\nrange = { start = 0, stop = 65535, step = 1 }\n";
    let keys = [
        "noise.seed",
        "sim.record_every",
        "observer.alpha1",
        "observer.alpha2",
        "observer.alpha3",
    ];
    let body: String = keys.iter().map(|k| axis.replace("KEY", k)).collect();
    for force in [false, true] {
        let e = sweep_forced(&body, force).unwrap_err();
        let m = e.to_string();
        assert!(m.contains(&(1u128 << 80).to_string()), "{m}");
        assert!(m.contains(if force { "200000" } else { "10000" }), "{m}");
    }
    // A count that would allocate 2^63 values is refused by the range itself.
    let e = sweep_forced(
        "[[axis]]\nkey = \"sim.t_end\"\nrange = { start = 1.0, stop = 2.0, count = 9223372036854775807 }\n",
        true,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("more than the limit of 1000000 values"),
        "{e}"
    );
    // Integer ranges spanning all of i64 do not overflow.
    let e = sweep_forced(
        "[[axis]]\nkey = \"noise.seed\"\nrange = { start = -9223372036854775808, stop = 9223372036854775807, step = 1 }\n",
        true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("values per range"), "{e}");
}

#[test]
fn an_invalid_combination_is_reported_before_any_run() {
    let e = sweep(
        r#"
set = ["sim.t_end=0.5"]
[[axis]]
key = "sim.control_period"
values = [0.001, 0.00015]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [-1.0, 0.25]]
"#,
    )
    .unwrap_err();
    let SweepError::Runs { total, invalid, .. } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(*total, 4);
    let idx: Vec<usize> = invalid.iter().map(|r| r.index).collect();
    assert_eq!(idx, vec![1, 2, 3]);
    assert_eq!(
        invalid[0].values,
        vec![
            ("sim.control_period".to_string(), "0.001".to_string()),
            (
                "controller.k_position".to_string(),
                "[-1.0, 0.25]".to_string()
            )
        ]
    );
    let m = e.to_string();
    assert!(m.contains("nothing was run"), "{m}");
    assert!(m.contains("run 2 (sim.control_period = 0.00015"), "{m}");
    assert!(m.contains("whole multiple"), "{m}");
    assert!(
        m.contains("controller.k_position[1] = -1 (set by axis 2)"),
        "{m}"
    );
}

#[test]
fn bad_sweep_files_are_refused_with_their_line() {
    let m = err("[[axes]]\nkey = \"sim.dt\"\n");
    assert!(m.contains("test-sweep.toml:2:"), "{m}");
    assert!(
        m.contains("unknown field `axes`") && m.contains("did you mean `axis`"),
        "{m}"
    );
    let m = err("mode = \"grd\"\n");
    assert!(m.contains("did you mean `grid`"), "{m}");
    let m = err("seeds = 0\n");
    assert!(m.contains("seeds") && m.contains(">= 1"), "{m}");
    let m = err("set = [\"sim.dtt=1\"]\n");
    assert!(
        m.contains("base scenario") && m.contains("did you mean `dt`"),
        "{m}"
    );
    assert!(m.contains("set by the sweep's `set`"), "{m}");
    let m = err(
        "[[axis]]\nkey = \"sim.dt\"\nvalues = [1e-4]\n[[axis]]\nkey = \"sim.dt\"\nvalues = [2e-4]\n",
    );
    assert!(
        m.contains("axis 2") && m.contains("same key as axis 1"),
        "{m}"
    );
    let m = err("seeds = 2\n[[axis]]\nkey = \"noise.seed\"\nvalues = [1, 2]\n");
    assert!(m.contains("sets noise.seed per run"), "{m}");
    let m = Sweep::from_text("base = \"missing.toml\"\n", Path::new("dir/s.toml"), false)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("dir/missing.toml") && m.contains("cannot be read"),
        "{m}"
    );
}

#[test]
fn a_seed_sweep_without_noise_warns() {
    let s = sweep("seeds = 2\nset = [\"sim.t_end=0.1\"]\n").unwrap();
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].contains("identical"), "{:?}", s.warnings);
}

#[test]
fn a_seed_sweep_over_a_random_link_does_not_warn_unless_the_link_has_its_own_seed() {
    let base = repo().join("scenarios/links/random-link.toml");
    let plan = |set: &str| {
        let text = format!(
            "base = \"{}\"\nseeds = 2\nset = [\"sim.t_end=0.1\"{set}]\n",
            base.display()
        );
        Sweep::from_text(&text, Path::new("test-sweep.toml"), false).unwrap()
    };
    let s = plan("");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let s = plan(", \"delay.state.seed=5\", \"delay.input.seed=6\"");
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
}

#[test]
fn an_output_directory_with_foreign_content_needs_force() {
    let dir = tempfile::tempdir().unwrap();
    check_out_dir(&dir.path().join("new"), false).unwrap();
    check_out_dir(dir.path(), false).unwrap();
    // Files that look like a sweep's but carry no marker are not ours.
    std::fs::write(dir.path().join("results.csv"), "").unwrap();
    assert!(check_out_dir(dir.path(), false).is_err());
    std::fs::remove_file(dir.path().join("results.csv")).unwrap();
    // A published sweep is ours: it may be written again.
    let s = sweep("set = [\"sim.t_end=0.05\"]\n").unwrap();
    s.run(dir.path(), &opts(1)).unwrap();
    check_out_dir(dir.path(), false).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    let m = check_out_dir(dir.path(), false).unwrap_err().to_string();
    assert!(m.contains("notes.txt") && m.contains("--force"), "{m}");
    check_out_dir(dir.path(), true).unwrap();
    let file = dir.path().join("notes.txt");
    let m = check_out_dir(&file, true).unwrap_err().to_string();
    assert!(m.contains("not a directory"), "{m}");
}
