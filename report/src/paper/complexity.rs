//! Table 4.3 from the newest complexity report (`results/complexity/*.json`, `tptf complexity
//! --out`): its Markdown, CSV and LaTeX, its figure, and the model sizes other figures use.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tptf_runner::error::{Context, Result};

/// The newest complexity report (`tptf complexity --out`) in `dir` with its path.
fn complexity_report(dir: &Path) -> Result<Option<(PathBuf, serde_json::Value)>> {
    let Ok(listing) = std::fs::read_dir(dir) else { return Ok(None) };
    let mut files: Vec<PathBuf> = listing
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let Some(file) = files.pop() else { return Ok(None) };
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
    let report: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
    Ok(Some((file, report)))
}

/// Table 4.3's columns: name, the path of our number in a report's model entry, the key of the
/// thesis's number in its `thesis_table_4_3`.
const COMPLEXITY_COLUMNS: [(&str, &str, &str); 7] = [
    ("forward GFLOPs", "thesis_convention/forward_gflops", "forward_gflops"),
    ("train GFLOPs", "thesis_convention/total_gflops", "total_gflops"),
    ("forward GMACs", "thesis_convention/forward_gmacs", "forward_gmacs"),
    ("train GMACs", "thesis_convention/total_gmacs", "total_gmacs"),
    ("params (M)", "params_m", "params_m"),
    ("memory (MiB)", "memory/mib", "memory_mb"),
    ("size (MiB)", "size_mib", "size_mb"),
];

/// The number at `path` (`a/b`) of a JSON value.
fn json_number(v: &serde_json::Value, path: &str) -> Option<f64> {
    path.split('/').fold(v.clone(), |v, k| v[k].clone()).as_f64()
}

/// A model's size and cost for the model-size figure (Table 4.4): ours as counted in the newest
/// complexity report (paper-size models) and the thesis's Table 4.3 row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSize {
    /// Parameters, millions (ours).
    pub params_m: f64,
    /// Forward GFLOPs under the thesis's convention (ours).
    pub forward_gflops: f64,
    /// The thesis's parameters, millions.
    pub thesis_params_m: f64,
    /// The thesis's forward GFLOPs.
    pub thesis_forward_gflops: f64,
}

/// Every model's [`ModelSize`] from the newest complexity report in `dir` (empty without one).
pub fn model_sizes(dir: &Path) -> Result<BTreeMap<String, ModelSize>> {
    let Some((_, report)) = complexity_report(dir)? else { return Ok(BTreeMap::new()) };
    let mut out = BTreeMap::new();
    for m in report["models"].as_array().into_iter().flatten() {
        let th = &m["thesis_table_4_3"];
        let size = (|| {
            Some(ModelSize {
                params_m: json_number(m, "params_m")?,
                forward_gflops: json_number(m, "thesis_convention/forward_gflops")?,
                thesis_params_m: json_number(th, "params_m")?,
                thesis_forward_gflops: json_number(th, "forward_gflops")?,
            })
        })();
        if let (Some(name), Some(size)) = (m["model"].as_str(), size) {
            out.insert(name.to_string(), size);
        }
    }
    Ok(out)
}

/// Table 4.3 as bars (`paper/figures/table-4.3.{svg,png}`): per column, ours beside the
/// thesis's for every model (None when there is no report).
pub fn complexity_figure(dir: &Path) -> Result<Option<crate::plot::Figure>> {
    let Some((file, report)) = complexity_report(dir)? else { return Ok(None) };
    let models: Vec<&serde_json::Value> =
        report["models"].as_array().into_iter().flatten().collect();
    let names: Vec<String> =
        models.iter().map(|m| m["model"].as_str().unwrap_or("?").to_string()).collect();
    let panels = [0usize, 1, 4, 5]
        .iter()
        .map(|&c| {
            let (name, ours, thesis) = COMPLEXITY_COLUMNS[c];
            let bars =
                |label: &str, f: &dyn Fn(&serde_json::Value) -> Option<f64>| crate::plot::Bars {
                    label: label.into(),
                    values: models.iter().map(|m| f(m)).collect(),
                };
            (
                name.to_string(),
                vec![
                    bars("ours", &|m| json_number(m, ours)),
                    bars("thesis", &|m| json_number(&m["thesis_table_4_3"], thesis)),
                ],
            )
        })
        .collect::<Vec<_>>();
    let title = format!(
        "Table 4.3: complexity per model, ours (counted under the thesis's convention; {}) and the thesis's",
        file.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    );
    Ok(Some(crate::plot::bars_figure(&title, &names, &panels, 2)?))
}

/// Table 4.3 from the newest complexity report in `dir`: Markdown, CSV and LaTeX (None when
/// there is no report).
pub fn render_complexity(dir: &Path) -> Result<Option<(String, String, String)>> {
    let Some((file, report)) = complexity_report(dir)? else { return Ok(None) };
    let p = &report["provenance"];
    let mut md = format!(
        "# Table 4.3: complexity of the models\n\nOurs (counted under the thesis's convention; \
         memory: {}) beside the thesis's number, from `{}` (commit {}, {}). The true cost of a \
         training step is in that report's `true_step`.\n\n| model | {} |\n|---|{}|\n",
        report["models"][0]["memory"]["method"].as_str().unwrap_or("see the report"),
        file.display(),
        p["commit"].as_str().unwrap_or("?"),
        p["cpu"].as_str().unwrap_or("?"),
        COMPLEXITY_COLUMNS
            .iter()
            .map(|c| format!("{} ours / thesis", c.0))
            .collect::<Vec<_>>()
            .join(" | "),
        COMPLEXITY_COLUMNS.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    let mut csv = String::from("model");
    for c in &COMPLEXITY_COLUMNS {
        csv.push_str(&format!(",{0} (ours),{0} (thesis)", c.0));
    }
    csv.push('\n');
    let mut tex = String::from("% Table 4.3: generated by `tptf paper`.\n\\begin{tabular}{l");
    tex.push_str(&"r".repeat(COMPLEXITY_COLUMNS.len()));
    tex.push_str("}\n\\hline\nmodel");
    for c in &COMPLEXITY_COLUMNS {
        tex.push_str(&format!(" & {}", c.0));
    }
    tex.push_str(" \\\\\n\\hline\n");
    for m in report["models"].as_array().into_iter().flatten() {
        let name = m["model"].as_str().unwrap_or("?");
        let th = &m["thesis_table_4_3"];
        let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.2}"));
        let cells: Vec<(String, String)> = COMPLEXITY_COLUMNS
            .iter()
            .map(|c| (fmt(json_number(m, c.1)), fmt(json_number(th, c.2))))
            .collect();
        md.push_str(&format!(
            "| {name} | {} |\n",
            cells.iter().map(|(o, t)| format!("{o} / {t}")).collect::<Vec<_>>().join(" | ")
        ));
        csv.push_str(name);
        tex.push_str(name);
        for (o, t) in &cells {
            csv.push_str(&format!(",{o},{t}"));
            tex.push_str(&format!(" & {o} ({t})"));
        }
        csv.push('\n');
        tex.push_str(" \\\\\n");
    }
    tex.push_str("\\hline\n\\end{tabular}\n");
    Ok(Some((md, csv, tex)))
}
