//! The table renderer on synthetic results with known answers: L4 against all checkpoints, the
//! thesis's SD convention, and the cross-task aggregate that reproduces Table A.5's
//! "50.9 (20.3)" from Table 4.1's own cells.

mod common;

use ravens_bridge::EpisodeResult;
use std::path::{Path, PathBuf};
use tptf_episode::write_atomic;
use tptf_report::paper::{
    learning_curves, read_thesis_csv, table_figure_panels, table_figures, table_rows, Results,
};
use tptf_report::plot::Point;
use tptf_runner::grid::{self, Family, Over, RunKey, ScaleSpec, TableSpec};
use tptf_runner::scores::{CheckpointEval, Score};

fn configs() -> PathBuf {
    common::repo().join("configs")
}

fn episode(seed: u64, percent: f64) -> EpisodeResult {
    let total_reward = percent / 100.0;
    EpisodeResult {
        seed,
        total_reward,
        steps: 1,
        rewards: vec![total_reward],
        done: false,
        timed_out: false,
    }
}

/// Writes an exported single-task run of `model` on `task` at the paper scale whose
/// checkpoints are given as (iteration, episode rewards in percent).
fn fake_run(root: &Path, model: &str, task: &str, demos: usize, checkpoints: &[(u64, Vec<f64>)]) {
    fake_run_with(root, "paper", model, task, demos, checkpoints, |_| {});
}

/// [`fake_run`] at the scale of `configs/grid/<scale>.yaml`, the grid's config changed by
/// `edit`.
fn fake_run_with(
    root: &Path,
    scale_name: &str,
    model: &str,
    task: &str,
    demos: usize,
    checkpoints: &[(u64, Vec<f64>)],
    edit: impl Fn(&mut tptf_runner::experiment::ExperimentConfig),
) {
    let scale =
        ScaleSpec::from_yaml_file(&configs().join(format!("grid/{scale_name}.yaml"))).unwrap();
    let family = Family::SingleTask { task: task.into() };
    let key = RunKey { model: model.into(), family, demos, seed: 0 };
    fake_grid_run(root, &scale, &key, checkpoints, edit);
}

/// The key of the seed-0 single-task run of `model` on `task` at 10 demos.
fn single(model: &str, task: &str) -> RunKey {
    RunKey {
        model: model.into(),
        family: Family::SingleTask { task: task.into() },
        demos: 10,
        seed: 0,
    }
}

/// An exported single-task run `key` of grid `scale` (`grid/<its name>/`), its config changed
/// by `edit`, whose checkpoints are given as (iteration, episode rewards in percent).
fn fake_grid_run(
    root: &Path,
    scale: &ScaleSpec,
    key: &RunKey,
    checkpoints: &[(u64, Vec<f64>)],
    edit: impl Fn(&mut tptf_runner::experiment::ExperimentConfig),
) {
    let multi_tasks = match key.family {
        Family::MultiTask { .. } => scale.tasks.clone().unwrap_or_default(),
        Family::SingleTask { .. } => Vec::new(),
    };
    let mut cfg = grid::experiment(
        key,
        scale,
        &multi_tasks,
        &configs(),
        Path::new("runs"),
        Path::new("data"),
    )
    .unwrap();
    edit(&mut cfg);
    let dir = root.join("grid").join(scale.grid_name()).join(&cfg.name);
    write_atomic(&dir.join("config.yaml"), serde_yaml::to_string(&cfg).unwrap().as_bytes())
        .unwrap();
    // The loss log the export carries: one row per checkpoint's iteration, 900 s each.
    let mut loss = String::from(
        "# tptf train from iteration 0: commit c, host h, cpu Test(R) CPU (2 cores, 2 torch \
         threads), device cpu, precision fp32, t; config: config.yaml\n\
         iteration,pick_loss,place_loss,seconds\n",
    );
    for (it, _) in checkpoints {
        loss.push_str(&format!("{it},1.0,1.0,900.0\n"));
    }
    write_atomic(&dir.join("loss.csv"), loss.as_bytes()).unwrap();
    // A multi-task run scores each task in its own folder.
    let eval_dirs: Vec<PathBuf> = match &cfg.multi_task {
        Some(_) => cfg.tasks().iter().map(|t| dir.join("eval").join(t)).collect(),
        None => vec![dir.join("eval")],
    };
    for ((it, rewards), eval_dir) in
        checkpoints.iter().flat_map(|c| eval_dirs.iter().map(move |d| (c, d)))
    {
        let episodes: Vec<EpisodeResult> =
            rewards.iter().enumerate().map(|(i, &r)| episode(2 * i as u64 + 1, r)).collect();
        let eval = CheckpointEval {
            iteration: *it,
            score: Score::of(&episodes),
            seconds: 1.0,
            steal_fraction: None,
            episodes,
            episode_seconds: Vec::new(),
            provenance: None,
            weights: None,
        };
        let path = eval_dir.join(format!("iter-{it:06}.json"));
        write_atomic(&path, serde_json::to_string(&eval).unwrap().as_bytes()).unwrap();
    }
}

#[test]
fn table_a5s_50_9_20_3_is_the_mean_of_table_4_1s_task_means_and_task_sds() {
    let root = common::scratch("paper-a5");
    let thesis = read_thesis_csv(&configs().join("tables/thesis/table-4.1.csv")).unwrap();
    // Every task's L4 checkpoints: two episodes at mean ± SD, so each checkpoint has exactly
    // the thesis's mean and SD (rewards outside [0, 1] are fine for the arithmetic). A first,
    // earlier checkpoint at 0% is outside L4.
    for task in tptf_episode::tasks::TASKS {
        let v = thesis[&("tptf".to_string(), task.to_string(), 1, None, Over::L4)];
        let sd = v.sd.unwrap();
        let mut cps = vec![(36_000, vec![0.0, 0.0])];
        cps.extend((37..=40).map(|k| (k * 1000, vec![v.mean - sd, v.mean + sd])));
        fake_run(&root, "tptf", task, 1, &cps);
    }
    let spec = TableSpec::from_yaml_file(&configs().join("tables/a.5.yaml")).unwrap();
    let mut results = Results::new(&root.join("grid"));
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let row = rows.iter().find(|r| r.model == "tptf" && r.demos == 1).unwrap();
    let ours = row.ours.clone().expect("the synthetic runs give the cell a value");
    assert_eq!((ours.tasks, ours.episodes), (10, 80));
    assert_eq!(format!("{:.1} ({:.1})", ours.mean, ours.sd_thesis), "50.9 (20.3)");
    let th = row.thesis.unwrap();
    assert_eq!((th.mean, th.sd), (50.9, Some(20.3)));
    // The same runs over all checkpoints include the 0% one: A.4's cell is lower.
    let spec = TableSpec::from_yaml_file(&configs().join("tables/a.4.yaml")).unwrap();
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let all =
        rows.iter().find(|r| r.model == "tptf" && r.demos == 1).unwrap().ours.clone().unwrap();
    assert!((all.mean - ours.mean * 4.0 / 5.0).abs() < 1e-9, "{all:?}");
    assert_eq!(all.episodes, 100);
    // Cells without runs are missing, not zero.
    assert!(rows.iter().filter(|r| r.model != "tptf" || r.demos != 1).all(|r| r.ours.is_none()));
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_cell_of_two_training_seeds_pools_both_runs_shows_each_seeds_mean_and_waits_for_both() {
    let root = common::scratch("paper-seeds");
    let mut long = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    long.grid = "cpu-long".into();
    long.seeds.insert("block-insertion".into(), vec![0, 1]);
    let spec = TableSpec::from_yaml_file(&configs().join("tables/4.1.yaml")).unwrap();
    let key = |seed| RunKey {
        model: "sptptf".into(),
        family: Family::SingleTask { task: "block-insertion".into() },
        demos: 10,
        seed,
    };
    let cps = |percent: f64| -> Vec<(u64, Vec<f64>)> {
        (5..=8).map(|k| (k * 250, vec![percent, percent])).collect()
    };
    let cell = |results: &mut Results| {
        let rows = table_rows(&spec, &configs().join("tables"), results).unwrap();
        rows.into_iter()
            .find(|r| {
                r.model == "sptptf"
                    && r.task == "block-insertion"
                    && r.demos == 10
                    && r.over == Over::L4
            })
            .and_then(|r| r.ours)
    };
    fake_grid_run(&root, &long, &key(0), &cps(100.0), |_| {});
    let mut results = Results::new(&root.join("grid")).with_grid(long.clone());
    assert_eq!(cell(&mut results), None, "seed 1 is not exported yet: the cell is missing");

    fake_grid_run(&root, &long, &key(1), &cps(50.0), |_| {});
    assert!(root.join("grid/cpu-long/cpu-long-sptptf-block-insertion-10-seed1").is_dir());
    let mut results = Results::new(&root.join("grid")).with_grid(long.clone());
    let ours = cell(&mut results).expect("both seeds exported");
    assert_eq!((ours.mean, ours.episodes), (75.0, 16));
    assert_eq!(ours.seed_means, [(0, 100.0), (1, 50.0)]);
    assert_eq!(ours.grid, "cpu-long");
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let (md, _, _) = tptf_report::paper::render(&spec, &rows);
    assert!(md.contains("100.0 (seed 0), 50.0 (seed 1)"), "{md}");

    // A grid that supersedes another reads its own cells first and the other's for the rest.
    let cpu = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let other = RunKey { model: "tptf".into(), ..key(0) };
    fake_grid_run(&root, &cpu, &other, &cps(20.0), |_| {});
    fake_grid_run(&root, &cpu, &key(0), &cps(10.0), |_| {});
    let mut results =
        Results::new(&root.join("grid")).with_grid(long.clone()).with_fallback(cpu.clone());
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let of = |model: &str| {
        rows.iter()
            .find(|r| {
                r.model == model
                    && r.task == "block-insertion"
                    && r.demos == 10
                    && r.over == Over::L4
            })
            .and_then(|r| r.ours.clone())
            .unwrap()
    };
    assert_eq!((of("sptptf").mean, of("sptptf").grid.as_str()), (75.0, "cpu-long"));
    assert_eq!((of("tptf").mean, of("tptf").grid.as_str()), (20.0, "cpu"));
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_paired_grid_keeps_the_order_unless_a_pair_outside_both_intervals_flips() {
    let root = common::scratch("paper-pairing");
    let cpu = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let quarter = ScaleSpec::from_yaml_file(&configs().join("grid/cpu-quarter.yaml")).unwrap();
    let tables: Vec<TableSpec> = grid::load_tables(&configs().join("tables"), "all").unwrap();
    let key = |model: &str| single(model, "block-insertion");
    // The last four checkpoints, 20 episodes each of reward 0 or 100, `p` of them 100.
    let cps = |p: usize| -> Vec<(u64, Vec<f64>)> {
        let share: Vec<f64> = (0..20).map(|i| if i < p { 100.0 } else { 0.0 }).collect();
        (5..=8).map(|k| (k * 250, share.clone())).collect()
    };
    let pair = || {
        tptf_report::pairing::pair(&root.join("grid"), &tables, &quarter, &cpu).unwrap().unwrap()
    };
    use tptf_report::pairing::TaskVerdict;
    for (model, p) in [("tptf", 18), ("sptptf", 17), ("tptf-xs", 4), ("transporter", 10)] {
        fake_grid_run(&root, &cpu, &key(model), &cps(p), |_| {});
    }
    // TpTf and SpTpTf swap places, inside both intervals (90 [83.4, 96.6] and 85): a tie.
    for (model, p) in [("tptf", 17), ("sptptf", 18), ("tptf-xs", 4)] {
        fake_grid_run(&root, &quarter, &key(model), &cps(p), |_| {});
    }
    let tasks = pair();
    assert_eq!(tasks.len(), 1);
    assert_eq!(tasks[0].verdict, TaskVerdict::Pending(vec!["transporter".into()]));
    let models: Vec<&str> = tasks[0].cells.iter().map(|(m, _, _)| m.as_str()).collect();
    assert_eq!(models, ["sptptf", "tptf", "tptf-xs", "transporter"], "the grid plans all four");

    fake_grid_run(&root, &quarter, &key("transporter"), &cps(10), |_| {});
    assert_eq!(pair()[0].verdict, TaskVerdict::Unchanged);
    let doc = tptf_report::pairing::document(&quarter, &cpu, &pair());
    assert!(doc.contains("| block-insertion | **order unchanged** |"), "{doc}");
    assert!(doc.contains("| sptptf / tptf | tie | tie | no |"), "{doc}");

    // TpTf-xs from 20 to 80 at quarter width: above the Transporter (50) where it was below,
    // a flip; against TpTf (85, interval [77.2, 92.8]; its own [71.2, 88.8]) a tie, and still
    // below SpTpTf (90), outside its interval as before: no flip.
    fake_grid_run(&root, &quarter, &key("tptf-xs"), &cps(16), |_| {});
    let tasks = pair();
    let flipped = vec![("tptf-xs".to_string(), "transporter".to_string())];
    assert_eq!(tasks[0].verdict, TaskVerdict::Changed(flipped));
    let doc = tptf_report::pairing::document(&quarter, &cpu, &tasks);
    assert!(doc.contains("**order changed** (tptf-xs / transporter)"), "{doc}");
    assert!(doc.contains("| tptf-xs / transporter | < | > | yes |"), "{doc}");
    assert!(doc.contains("| tptf / tptf-xs | > | tie | no |"), "{doc}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_paired_grid_gets_its_pairing_and_a_claims_page_only_once_it_supersedes_a_grid() {
    let root = common::scratch("paper-paired-site");
    let configs_dir = root.join("configs");
    common::copy_tree(&configs(), &configs_dir);
    let quarter = ScaleSpec::from_yaml_file(&configs().join("grid/cpu-quarter.yaml")).unwrap();
    let key = single("sptptf", "block-insertion");
    let results = root.join("results");
    let cps: Vec<(u64, Vec<f64>)> = (5..=8).map(|k| (k * 250, vec![100.0, 50.0])).collect();
    fake_grid_run(&results, &quarter, &key, &cps, |_| {});
    let cpu = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    fake_grid_run(&results, &cpu, &key, &cps, |_| {});
    let out = root.join("paper");
    tptf_report::site::render(&configs_dir, &results, &out).unwrap();
    assert!(out.join("cpu-quarter-pairing.md").exists());
    assert!(!out.join("cpu-quarter-scale.md").exists(), "a paired run alone decides no claim");

    let file = configs_dir.join("grid/cpu-quarter.yaml");
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(&file, format!("{text}\nsupersedes: cpu\n")).unwrap();
    let out = root.join("paper-superseding");
    tptf_report::site::render(&configs_dir, &results, &out).unwrap();
    assert!(out.join("cpu-quarter-pairing.md").exists());
    let claims = std::fs::read_to_string(out.join("cpu-quarter-scale.md")).unwrap();
    assert!(claims.contains("| claim | at the cpu grid | at the cpu-quarter scale |"), "{claims}");
    let index = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(index.contains("[cpu-quarter-scale.md](cpu-quarter-scale.md)"), "{index}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_committed_paper_is_what_tptf_paper_renders_from_the_committed_results() {
    let out = common::scratch("paper-committed");
    common::run_ok(common::tptf().args(["paper", "--results", "results", "--out"]).arg(&out));
    let committed = common::repo().join("paper");
    let relative = |dir: &Path| -> Vec<PathBuf> {
        common::walk(dir).iter().map(|f| f.strip_prefix(dir).unwrap().to_path_buf()).collect()
    };
    let (ours, theirs) = (relative(&out), relative(&committed));
    assert_eq!(ours, theirs, "paper/ has other files than tptf paper writes: run make paper");
    for f in &ours {
        let same = std::fs::read(out.join(f)).unwrap() == std::fs::read(committed.join(f)).unwrap();
        assert!(same, "paper/{} differs from what tptf paper renders: run make paper", f.display());
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_per_task_cell_pools_its_checkpoints_and_averages_their_sds() {
    let root = common::scratch("paper-l4");
    // Five checkpoints; L4 = the last four: (100, 100), (0, 100), (50, 50), (100, 100).
    let cps = vec![
        (36_000, vec![0.0, 0.0]),
        (37_000, vec![100.0, 100.0]),
        (38_000, vec![0.0, 100.0]),
        (39_000, vec![50.0, 50.0]),
        (40_000, vec![100.0, 100.0]),
    ];
    fake_run(&root, "sptptf", "block-insertion", 10, &cps);
    let spec = TableSpec::from_yaml_file(&configs().join("tables/4.1.yaml")).unwrap();
    let mut results = Results::new(&root.join("grid"));
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let cell = |over: Over| {
        rows.iter()
            .find(|r| {
                r.model == "sptptf"
                    && r.task == "block-insertion"
                    && r.demos == 10
                    && r.over == over
            })
            .unwrap()
            .clone()
    };
    let l4 = cell(Over::L4).ours.unwrap();
    assert!((l4.mean - 75.0).abs() < 1e-9, "{l4:?}");
    // Per-checkpoint SDs 0, 50, 0, 0: the thesis's SD is 12.5; the pooled SD (of the
    // interval) is larger.
    assert!((l4.sd_thesis - 12.5).abs() < 1e-9, "{l4:?}");
    let pooled = (((25.0f64.powi(2) * 4.0) + 75.0f64.powi(2) + 25.0f64.powi(2) * 3.0) / 8.0).sqrt();
    assert!((l4.interval.1 - (75.0 + 1.96 * pooled / 8f64.sqrt())).abs() < 1e-9, "{l4:?}");
    assert_eq!(l4.episodes, 8);
    // Table 4.1 has only L4 cells; its thesis value is the thesis's.
    assert_eq!(cell(Over::L4).thesis.unwrap().mean, 99.5);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_multi_task_runs_curves_show_the_mean_over_tasks_and_each_task_in_a_figure_of_its_own() {
    let root = common::scratch("paper-multi-task-curves");
    let scale = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let key = RunKey {
        model: "sptptf".into(),
        family: Family::MultiTask { kappa: 1 },
        demos: 10,
        seed: 0,
    };
    fake_grid_run(&root, &scale, &key, &[(1000, vec![0.0; 4]), (2000, vec![100.0; 4])], |_| {});
    let out = root.join("paper");
    let written = learning_curves(&root.join("grid"), &["cpu"], &out).unwrap();
    let names: Vec<String> =
        written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    let mut expected = vec!["curves-cpu-multi-task-k1-10.svg".to_string()];
    let tasks = scale.tasks.clone().expect("the cpu grid names its tasks");
    expected.extend(tasks.iter().map(|t| format!("curves-cpu-multi-task-k1-{t}-10.svg")));
    expected.sort();
    let mut got = names.clone();
    got.sort();
    assert_eq!(got, expected, "the mean over tasks and one figure per task");
    assert!(written.iter().all(|p| p.exists()));
}

#[test]
fn table_figures_draw_our_cells_beside_the_thesiss_against_demos_and_kappa() {
    let root = common::scratch("paper-figures");
    let cps = vec![(39_000, vec![50.0, 100.0]), (40_000, vec![100.0, 100.0])];
    fake_run(&root, "sptptf", "block-insertion", 10, &cps);
    let mut results = Results::new(&root.join("grid"));
    let spec = TableSpec::from_yaml_file(&configs().join("tables/4.1.yaml")).unwrap();
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let figures = table_figure_panels(&spec, &rows);
    assert_eq!(figures.len(), 1);
    let (file, _, panels) = &figures[0];
    assert_eq!(file, "table-4.1-demos.svg");
    assert_eq!(panels.len(), 10, "one panel per task");
    let panel = panels.iter().find(|p| p.title == "block-insertion").unwrap();
    assert!(panel.log_x);
    let series = |label: &str| panel.series.iter().find(|s| s.label == label);
    // Ours: the one cell with a run, at 10 demos, with its interval and its scale named.
    let ours = series("sptptf (paper scale)").expect("our series");
    assert!(!ours.reference);
    let cell =
        rows.iter().find(|r| r.model == "sptptf" && r.task == "block-insertion" && r.demos == 10);
    let cell = cell.unwrap().ours.clone().unwrap();
    assert_eq!(ours.points, vec![Point { x: 10.0, y: 87.5, interval: Some(cell.interval) }]);
    // The thesis's: every demo count, no interval; models without a run have no series of ours.
    let thesis = series("sptptf (thesis)").expect("the thesis's series");
    assert!(thesis.reference);
    assert_eq!(thesis.points.iter().map(|p| p.x).collect::<Vec<_>>(), [1.0, 10.0, 100.0, 1000.0]);
    assert_eq!(thesis.points[1].y, 99.5);
    assert!(series("tptf (thesis)").is_some() && series("tptf (paper scale)").is_none());
    assert!(panels
        .iter()
        .filter(|p| p.title != "block-insertion")
        .all(|p| p.series.iter().all(|s| s.reference)));
    // The multi-task tables: against κ, per demo count (4.2) or with a panel per demo count (A.7).
    for (table, files, panels) in [("4.2", 4, 10), ("a.7", 1, 4)] {
        let spec =
            TableSpec::from_yaml_file(&configs().join(format!("tables/{table}.yaml"))).unwrap();
        let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
        let figures = table_figure_panels(&spec, &rows);
        assert_eq!(figures.len(), files, "{table}");
        assert!(figures.iter().all(|f| f.2.len() == panels && f.0.contains("kappa")), "{table}");
        let xs: Vec<f64> = figures[0].2[0].series[0].points.iter().map(|p| p.x).collect();
        assert_eq!(xs, [1.0, 10.0, 100.0], "{table}: the thesis's κ");
    }
    // Rendered: an SVG naming both series, and the same drawing as a PNG of its size.
    let figure = &table_figures(&spec, &rows, &Default::default()).unwrap()[0].1;
    let svg = &figure.svg;
    assert!(
        svg.starts_with("<svg")
            && svg.contains("sptptf (paper scale)")
            && svg.contains("sptptf (thesis)")
    );
    let decoder = png::Decoder::new(std::io::Cursor::new(figure.png.clone()));
    let mut reader = decoder.read_info().expect("the PNG decodes");
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let size = format!("width=\"{}\" height=\"{}\"", info.width, info.height);
    assert!(svg.contains(&size), "the PNG is {size}, as the SVG");
    // Drawn, not blank: axes, lines and (the compiled-in font's) text darken a few percent.
    let dark = pixels.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count();
    let share = dark as f64 / (info.width * info.height) as f64;
    assert!(share > 0.005 && share < 0.5, "{share} of the PNG's pixels are dark");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn the_model_size_figure_puts_the_thesiss_points_at_the_thesiss_sizes() {
    use tptf_report::paper::{size_figure_panels, ModelSize};
    let root = common::scratch("paper-size");
    let mut results = Results::new(&root.join("grid"));
    let spec = TableSpec::from_yaml_file(&configs().join("tables/4.4.yaml")).unwrap();
    let rows = table_rows(&spec, &configs().join("tables"), &mut results).unwrap();
    let size = |p: f64, g: f64| ModelSize {
        params_m: p + 1.0,
        forward_gflops: g + 1.0,
        thesis_params_m: p,
        thesis_forward_gflops: g,
    };
    let sizes: std::collections::BTreeMap<String, ModelSize> = [
        ("tptf", size(23.0, 47.0)),
        ("tptf-xs", size(10.0, 21.0)),
        ("sptptf", size(15.0, 14.0)),
        ("transporter", size(29.0, 139.0)),
    ]
    .into_iter()
    .map(|(m, s)| (m.to_string(), s))
    .collect();
    let figures = size_figure_panels(&spec, &rows, &sizes);
    assert_eq!(figures.len(), 1);
    let (file, _, panels) = &figures[0];
    assert_eq!(file, "table-4.4-size.svg");
    assert_eq!(panels.len(), 4, "params and GFLOPs, for each of all and L4");
    let params = &panels[0];
    let single = params.series.iter().find(|s| s.label == "single-task (thesis)").unwrap();
    assert_eq!(single.points.iter().map(|p| p.x).collect::<Vec<_>>(), [10.0, 15.0, 23.0, 29.0]);
    assert_eq!(params.series.len(), 4, "single-task and three κ, all the thesis's: no run here");
    assert_eq!(params.notes.len(), 4, "each model named at its size");
    // Other tables get no size figure.
    let spec41 = TableSpec::from_yaml_file(&configs().join("tables/4.1.yaml")).unwrap();
    assert!(size_figure_panels(&spec41, &rows, &sizes).is_empty());
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_claim_is_pending_until_its_runs_exist_and_then_decided_by_its_interval() {
    let root = common::scratch("paper-claims");
    let scale = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let tasks = scale.tasks.clone().unwrap();
    // Single-task only, every task: TpTf 90% against the Transporter's 85% (20 episodes at
    // each of the last four checkpoints, rewards 0 or 100); TpTf-xs far below TpTf.
    let share =
        |p: usize| -> Vec<f64> { (0..20).map(|i| if i < p { 100.0 } else { 0.0 }).collect() };
    let checkpoints = |p: usize| -> Vec<(u64, Vec<f64>)> {
        [1250, 1500, 1750, 2000].iter().map(|&it| (it, share(p))).collect()
    };
    // The heads of the family runs: the grid's TpTf here has one stage, whatever the grid's
    // default, and the ablation's variant two.
    let stages = |n: i64| {
        move |cfg: &mut tptf_runner::experiment::ExperimentConfig| {
            let mut model = serde_yaml::to_value(&cfg.model).unwrap();
            let backbone = model["backbone"].as_mapping_mut().unwrap();
            backbone.insert("head_stages".into(), n.into());
            backbone.remove("head_block_stages");
            if n == 2 {
                backbone.insert("head_block_stages".into(), 1.into());
            }
            cfg.model = serde_yaml::from_value(model).unwrap();
        }
    };
    let (one_stage, two_stages) = (stages(1), stages(2));
    for task in &tasks {
        fake_run_with(&root, "cpu", "tptf", task, 10, &checkpoints(18), one_stage);
        fake_run_with(&root, "cpu", "transporter", task, 10, &checkpoints(17), |_| {});
        fake_run_with(&root, "cpu", "tptf-xs", task, 10, &checkpoints(8), |_| {});
        fake_run_with(&root, "cpu", "sptptf", task, 10, &checkpoints(18), |_| {});
    }
    // The head-stage ablation on block-insertion only: two stages at 100% against the grid's
    // one stage at 90%.
    let variant = root.join("ablation");
    fake_run_with(&variant, "cpu", "tptf", "block-insertion", 10, &checkpoints(20), two_stages);
    let thesis =
        tptf_report::paper::read_all_thesis_csvs(&configs().join("tables/thesis")).unwrap();
    let sizes = std::collections::BTreeMap::new();
    let ctx = tptf_report::claims::Context::new(&scale, &thesis, &sizes);
    let mut results = Results::new(&root.join("grid"));
    let planned = ["block-insertion", "align-box-corner"].map(|t| ("tptf".into(), t.into()));
    let mut ablation = tptf_report::claims::Ablation {
        results: Results::new(&variant.join("grid")),
        planned: planned.to_vec(),
    };
    let claims = tptf_report::claims::document(&mut results, &mut ablation, &ctx)
        .unwrap()
        .expect("cpu runs exist");
    let doc = claims.markdown;
    // One panel per claim, the sides named as the models.
    for title in ["1. single-task", "2. multi-task", "3. κ, per model", "4. SpTpTf", "5. TpTf-xs"]
    {
        assert!(claims.figure.svg.contains(title), "{title}");
    }
    assert!(doc.contains("](figures/cpu-scale.svg)"));
    let verdict = |id: &str| -> String {
        let line = doc.lines().find(|l| l.starts_with(&format!("| {id}. "))).unwrap();
        line.rsplit("**").nth(1).unwrap().to_string()
    };
    // 90 - 85 = +5 points. Paired by seed: one seed of 20 differs (by 100 at every L4
    // checkpoint), se 5.0 per task, 2.5 over four tasks, interval [+0.1, +9.9]: above -5, so
    // TpTf matches.
    assert_eq!(verdict("1"), "holds", "{doc}");
    // Multi-task claims, and those over every setting, wait for the multi-task runs.
    for id in ["2", "3", "4", "5"] {
        assert_eq!(verdict(id), "pending", "claim {id}");
    }
    // The single-task line of claim 5 is decided already: 40 - 90 is far below -5.
    let xs = doc.split("## 5.").nth(1).unwrap();
    assert!(xs.contains("| single-task, 10 demos | 4 | 40.0 | 90.0 | -50.0"), "{xs}");
    assert!(xs.lines().any(|l| l.starts_with("| single-task") && l.ends_with("| does not hold |")));
    // The thesis's own cross-task numbers sit beside ours, labelled.
    assert!(doc.contains("| tptf | single-task, 10 demos | 4 of 4 | 90.0 (30.0)"), "{doc}");
    assert!(doc.contains("thesis L4 (ten tasks)"));
    assert!(doc.contains("| single-task, 10 demos | 4 | 90.0 | 85.0 | +5.0 [+0.1, +9.9] | holds |"));
    // Each row is also said in words, from the same numbers.
    assert!(doc.contains(
        "- single-task, 10 demos: TpTf − Transporter = +5.0 [+0.1, +9.9] points over 4 task(s); \
         the interval lies above −5, so it holds."
    ));
    assert!(xs.contains("- multi-task κ = 1, 10 demos: no task has both runs yet (pending)."));
    // Claim 2 says where the thesis qualifies it, and that the cpu grid's 10 demos are there.
    let two = doc.split("## 2.").nth(1).unwrap().split("## 3.").next().unwrap();
    assert!(two.contains("The thesis qualifies this claim itself"), "{two}");
    assert!(two.contains("Every multi-task setting here has at most 10 demonstrations"), "{two}");
    // What the runs cost, from their loss logs (4 rows of 900 s: 1 h a run) and evaluation
    // files (4 of 1 s).
    let cost = doc.split("## What the runs cost").nth(1).expect("a cost section");
    assert!(cost.contains("CPUs: Test(R) CPU."), "{cost}");
    assert!(cost.contains("| tptf | 4.00 (4) | - | - | 4.00 | 0.00 | 4.00 (4) |"), "{cost}");
    assert!(cost.contains("| all |  |  |  | 16.00 | 0.02 | 16.02 (16) |"), "{cost}");
    // +10 points, but from two seeds of 20 (the same two at every checkpoint): paired by seed
    // the interval is [-3.5, +23.5], not above 0. Counting the 80 episodes
    // as independent would have put it at about ±6.6, above 0.
    // The ablation's run is counted apart from the grid's: 4 rows of 900 s, 4 evaluations of 1 s.
    assert!(
        cost.contains("| tptf | 1.00 | 0.00 | 1.00 (1) |\n| all | 1.00 | 0.00 | 1.00 (1) |"),
        "{cost}"
    );
    let section = doc.split("## The weakest").nth(1).unwrap();
    assert!(
        section.contains("| tptf | block-insertion | 100.0 | 90.0 | +10.0 [-3.5, +23.5] |"),
        "{section}"
    );
    // Its decision waits for the ablation's other task.
    assert!(section.contains("| tptf | align-box-corner | pending | 90.0 | - |"), "{section}");
    assert!(
        section.contains("Decision (TpTf): pending until align-box-corner has both runs."),
        "{section}"
    );

    // Both tasks, two stages far ahead on both: they should become the default, and the
    // section says the grid (one stage) does not follow yet.
    fake_run_with(&variant, "cpu", "tptf", "align-box-corner", 10, &checkpoints(20), two_stages);
    let mut results = Results::new(&root.join("grid"));
    ablation.results = Results::new(&variant.join("grid"));
    let doc = tptf_report::claims::document(&mut results, &mut ablation, &ctx).unwrap().unwrap();
    let section = doc.markdown.split("## The weakest").nth(1).unwrap().to_string();
    assert!(section.contains("| tptf | across 2 task(s) | | | +10.0 [+0.5, +19.5] |"), "{section}");
    assert!(
        section.contains(
            "Decision (TpTf): two stages are better beyond the interval (+10.0 [+0.5, +19.5] \
             over 2 task(s)): they should be the default, but the grid still trains one stage"
        ),
        "{section}"
    );
    // An ablation whose runs mix the variants, or train the grid's own, is refused.
    fake_run_with(&variant, "cpu", "tptf", "align-box-corner", 10, &checkpoints(20), one_stage);
    let mut check = |needle: &str| {
        let mut results = Results::new(&root.join("grid"));
        ablation.results = Results::new(&variant.join("grid"));
        let err = tptf_report::claims::document(&mut results, &mut ablation, &ctx).err().unwrap();
        assert!(format!("{err:#}").contains(needle), "{err:#}");
    };
    check("the tptf runs mix head variants ({1, 2} stages)");
    fake_run_with(&variant, "cpu", "tptf", "block-insertion", 10, &checkpoints(20), one_stage);
    check("must hold the other variant");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_superseding_grid_says_per_claim_whether_its_verdict_changed_and_from_which_rows() {
    let root = common::scratch("paper-changed");
    let cpu = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let mut long = cpu.clone();
    long.grid = "cpu-long".into();
    long.supersedes = Some("cpu".into());
    let share =
        |p: usize| -> Vec<f64> { (0..20).map(|i| if i < p { 100.0 } else { 0.0 }).collect() };
    let checkpoints = |p: usize| -> Vec<(u64, Vec<f64>)> {
        [1250, 1500, 1750, 2000].iter().map(|&it| (it, share(p))).collect()
    };
    // Single-task, every task: TpTf 90 against the Transporter's 85 in the old grid, 85
    // against 90 in the new one.
    for task in cpu.tasks.clone().unwrap() {
        for (g, tptf, transporter) in [(&cpu, 18, 17), (&long, 17, 18)] {
            let key = |model: &str| single(model, &task);
            fake_grid_run(&root, g, &key("tptf"), &checkpoints(tptf), |_| {});
            fake_grid_run(&root, g, &key("transporter"), &checkpoints(transporter), |_| {});
        }
    }
    let thesis =
        tptf_report::paper::read_all_thesis_csvs(&configs().join("tables/thesis")).unwrap();
    let sizes = std::collections::BTreeMap::new();
    let doc = |g: &ScaleSpec, previous, superseded_by| {
        let ctx = tptf_report::claims::Context {
            previous,
            superseded_by,
            ..tptf_report::claims::Context::new(g, &thesis, &sizes)
        };
        let mut results = Results::new(&root.join("grid")).with_grid(g.clone());
        let mut ablation = tptf_report::claims::Ablation {
            results: Results::new(&root.join("ablation/grid")),
            planned: Vec::new(),
        };
        tptf_report::claims::document(&mut results, &mut ablation, &ctx).unwrap().unwrap()
    };
    let old = doc(&cpu, None, Some("cpu-long"));
    assert!(old.markdown.contains("This grid is superseded by cpu-long"), "{}", old.markdown);
    assert_eq!(old.verdicts[0].verdict, tptf_report::claims::Verdict::Holds);
    let previous = tptf_report::claims::Previous { grid: "cpu", verdicts: &old.verdicts };
    // A plan of three runs: TpTf's two priced at 1.5 h each, the Transporter's without an
    // evaluation time.
    let planned = |model: &str, eval_seconds| tptf_runner::grid::plan::PlannedRun {
        name: format!("run-{model}"),
        model: model.into(),
        trains_on: "block-insertion".into(),
        demos: 10,
        iterations: 2000,
        checkpoints: 8,
        eval_episodes: 160,
        train_seconds: Some(3600.0),
        eval_seconds,
    };
    let plan = tptf_runner::grid::plan::Plan {
        scale: tptf_runner::experiment::Scale::Cpu,
        tables: vec!["4.1".into()],
        runs: vec![
            planned("tptf", Some(1800.0)),
            planned("tptf", Some(1800.0)),
            planned("transporter", None),
        ],
        iterations: 6000,
        eval_episodes: 480,
        hours: None,
        cost_basis: Vec::new(),
    };
    let ctx = tptf_report::claims::Context {
        previous: Some(previous),
        plan: Some(&plan),
        ..tptf_report::claims::Context::new(&long, &thesis, &sizes)
    };
    let mut results = Results::new(&root.join("grid")).with_grid(long.clone());
    let mut ablation = tptf_report::claims::Ablation {
        results: Results::new(&root.join("ablation/grid")),
        planned: Vec::new(),
    };
    let new =
        tptf_report::claims::document(&mut results, &mut ablation, &ctx).unwrap().unwrap().markdown;
    // Spent beside planned, per model: four runs of 4 × 900 s spent, two runs planned.
    let cost = new.split("## What the runs cost").nth(1).unwrap();
    let row = |model: &str| cost.lines().find(|l| l.starts_with(&format!("| {model} |"))).unwrap();
    assert!(row("tptf").ends_with("| 4.00 (4) | 3.00 (2) |"), "{cost}");
    assert!(row("transporter").ends_with("| 4.00 (4) | - (1) |"), "{cost}");
    assert!(row("all").ends_with("| 8.01 (8) | - (3) |"), "{cost}");
    assert!(row("sptptf").ends_with("| 0.00 (0) | - (0) |"), "{cost}");
    // +5 [+0.1, +9.9] holds; -5 [-9.9, -0.1] contains the margin of -5: undecided.
    assert!(
        new.contains(
            "| 1. TpTf matches or beats the Transporter single-task (Table 4.1) | holds | \
             **undecided** | **changed** |"
        ),
        "{new}"
    );
    assert!(
        new.contains(
            "  - single-task, 10 demos, TpTf − Transporter: +5.0 [+0.1, +9.9] (holds) at cpu; \
             -5.0 [-9.9, -0.1] (undecided) here."
        ),
        "{new}"
    );
    let claim_2 = new.lines().find(|l| l.starts_with("| 2. ")).unwrap();
    assert!(claim_2.ends_with("| pending | **pending** | pending |"), "{claim_2}");
    assert!(!new.contains("superseded by"), "{new}");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_runs_cost_counts_the_stolen_share_its_loss_log_and_evaluations_record() {
    let root = std::env::temp_dir().join(format!("tptf-paper-steal-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let checkpoints = [(1, vec![100.0]), (2, vec![100.0]), (3, vec![100.0]), (4, vec![100.0])];
    fake_run_with(&root, "cpu", "tptf", "block-insertion", 10, &checkpoints, |_| {});
    let dir = root.join("grid/cpu/cpu-tptf-block-insertion-10");
    // Iterations 1-2 with half the machine's time stolen, 3-4 with none, as `tptf train`
    // writes them at its checkpoints (a resumed call's records sit above the header).
    use tptf_runner::loss_log::steal_comment;
    let loss = format!(
        "# tptf train from iteration 0: commit c, host h, cpu Test(R) CPU (2 cores, 2 torch \
         threads), device cpu, precision fp32, t; config: config.yaml\n{}\n\
         iteration,pick_loss,place_loss,seconds\n1,1.0,1.0,100.0\n2,1.0,1.0,300.0\n{}\n\
         3,1.0,1.0,50.0\n4,1.0,1.0,50.0\n",
        steal_comment(1, 2, 0.5),
        steal_comment(3, 4, 0.0),
    );
    write_atomic(&dir.join("loss.csv"), loss.as_bytes()).unwrap();
    assert_eq!(
        tptf_runner::loss_log::parse_steal_comment(&steal_comment(3, 4, 0.125)),
        Some((3, 4, 0.125))
    );
    let key = single("tptf", "block-insertion");
    // The first checkpoint's evaluation (1 s) had a quarter of the machine's time stolen.
    let eval_path = dir.join("eval/iter-000001.json");
    let mut eval: CheckpointEval =
        serde_json::from_str(&std::fs::read_to_string(&eval_path).unwrap()).unwrap();
    eval.steal_fraction = Some(0.25);
    write_atomic(&eval_path, serde_json::to_string(&eval).unwrap().as_bytes()).unwrap();
    let mut results = Results::new(&root.join("grid"));
    let cost = results.cost_at(tptf_runner::experiment::Scale::Cpu, &key).unwrap().unwrap();
    assert_eq!((cost.train_seconds, cost.eval_seconds), (500.0, 4.0));
    assert_eq!(cost.steal_recorded_seconds, 501.0);
    // Half of iterations 1-2's 400 s, and a quarter of the evaluation's second.
    assert_eq!(cost.stolen_seconds, 200.25);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_runs_builds_are_those_of_the_training_calls_whose_iterations_it_kept() {
    let root = common::scratch("paper-builds");
    let checkpoints = [(1, vec![100.0]), (2, vec![100.0]), (3, vec![100.0]), (4, vec![100.0])];
    fake_run_with(&root, "cpu", "tptf", "block-insertion", 10, &checkpoints, |_| {});
    let dir = root.join("grid/cpu/cpu-tptf-block-insertion-10");
    // Binary a trained from 0 and was restarted from 0 by binary b, which a third call
    // (binary b again, on another CPU with one thread) resumed at checkpoint 2.
    let call = |from: u64, binary: &str, cpu: &str, threads: u32| {
        format!(
            "# tptf train from iteration {from}: commit t, binary {binary}, host h, cpu {cpu} \
             (2 cores, {threads} torch threads), device cpu, precision fp32, u; config: \
             config.yaml\n"
        )
    };
    let (a, b) = ("a".repeat(40), "b".repeat(40));
    let loss = format!(
        "{}{}{}iteration,pick_loss,place_loss,seconds\n1,1,1,1\n2,1,1,1\n3,1,1,1\n4,1,1,1\n",
        call(0, &a, "Old CPU", 2),
        call(0, &b, "Test(R) CPU", 2),
        call(2, &b, "Other CPU", 1),
    );
    write_atomic(&dir.join("loss.csv"), loss.as_bytes()).unwrap();
    let key = single("tptf", "block-insertion");
    let mut results = Results::new(&root.join("grid"));
    let cost = results.cost_at(tptf_runner::experiment::Scale::Cpu, &key).unwrap().unwrap();
    let kept: Vec<(u64, u64, &str)> =
        cost.kept_calls().into_iter().map(|(f, l, c)| (f, l, c.cpu.as_str())).collect();
    assert_eq!(kept, [(1, 2, "Test(R) CPU"), (3, 4, "Other CPU")]);

    let scale = ScaleSpec::from_yaml_file(&configs().join("grid/cpu.yaml")).unwrap();
    let thesis =
        tptf_report::paper::read_all_thesis_csvs(&configs().join("tables/thesis")).unwrap();
    let sizes = std::collections::BTreeMap::new();
    let ctx = tptf_report::claims::Context::new(&scale, &thesis, &sizes);
    let mut ablation = tptf_report::claims::Ablation {
        results: Results::new(&root.join("ablation/grid")),
        planned: Vec::new(),
    };
    let doc = tptf_report::claims::document(&mut results, &mut ablation, &ctx).unwrap().unwrap();
    let section = doc.markdown.split("## Which builds and CPUs trained the runs").nth(1).unwrap();
    // Binary a's iterations were discarded: it is counted, not shown; the fake evaluation
    // files record no build.
    assert!(
        section.contains(
            "| cpu-tptf-block-insertion-10 | 1–2: bbbbbbb, Test(R) CPU (2 threads); 3–4: \
             bbbbbbb, Other CPU (1 thread) | 3 | - |"
        ),
        "{section}"
    );
    assert!(
        section.contains(
            "Runs: 1; builds that trained them: 1 (bbbbbbb (1 run(s))); runs trained by one \
             build throughout: 1; training calls discarded by a restart: 1."
        ),
        "{section}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}
