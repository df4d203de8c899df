//! The accuracy sweep's outputs: the CSV (and reading it back), the Markdown frontier tables,
//! and the Pareto frontier they share.

use super::{Compression, Row};
use crate::error::{Error, Result};
use crate::light::ShWindow;
use crate::scene::{BakeMethod, CoverageMode, Storage};

/// Indices of the rows on the Pareto frontier of (cost, error): no other row is at most as
/// costly and at most as wrong, and strictly better in one.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (c, e) = points[i];
            !points
                .iter()
                .any(|&(c2, e2)| c2 <= c && e2 <= e && (c2 < c || e2 < e))
        })
        .collect()
}

/// `March`, or `Sweep (budget)`.
pub fn method_label(method: BakeMethod, budget: f64) -> String {
    match method {
        BakeMethod::March => "March".into(),
        BakeMethod::Sweep => format!("Sweep ({budget})"),
    }
}

/// The transfer's form: `5 bands`, or `8 bands, CPCA 16 × 24`.
pub fn form_label(r: &Row) -> String {
    match r.compression {
        Compression::None => format!("{} bands", r.bands),
        Compression::Cpca => format!("{} bands, CPCA {} × {}", r.bands, r.clusters, r.weights),
    }
}

/// The CSV of a sweep (header plus one line per row).
pub fn csv(rows: &[Row]) -> String {
    let mut out = String::from(
        "env,bands,directions,storage,coverage,method,sweep_budget,window,compression,clusters,weights,values_per_voxel,bytes_per_voxel,bake_ms,frame_ms,frame_fragment_ms,rel_rmse,max_abs,image_rel_rmse\n",
    );
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.6e},{:.6e},{:.6e}\n",
            r.env,
            r.bands,
            r.directions,
            format!("{:?}", r.storage).to_lowercase(),
            format!("{:?}", r.coverage).to_lowercase(),
            format!("{:?}", r.method).to_lowercase(),
            if r.method == BakeMethod::Sweep {
                r.sweep_budget.to_string()
            } else {
                String::new()
            },
            r.window.name(),
            r.compression.name(),
            r.clusters,
            r.weights,
            r.values_per_voxel,
            r.bytes_per_voxel,
            r.bake_ms,
            r.frame_ms,
            r.frame_fragment_ms,
            r.rel_rmse,
            r.max_abs,
            r.image_rel_rmse
        ));
    }
    out
}

/// The environments of `rows`, each once, in first-seen order.
pub fn env_names(rows: &[Row]) -> Vec<&str> {
    let mut out: Vec<&str> = vec![];
    for r in rows {
        if !out.contains(&r.env.as_str()) {
            out.push(&r.env);
        }
    }
    out
}

/// Two Markdown tables per environment of its Pareto-optimal settings: bake time against
/// error, and texture-mode frame time against error with the memory each stores.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::new();
    for env in env_names(rows) {
        let sub: Vec<&Row> = rows.iter().filter(|r| r.env == env).collect();
        let front = |cost: &dyn Fn(&Row) -> f64| {
            let pts: Vec<(f64, f64)> = sub.iter().map(|r| (cost(r), r.rel_rmse)).collect();
            let mut front = pareto(&pts);
            front.sort_by(|a, b| pts[*a].0.total_cmp(&pts[*b].0));
            front
        };
        out.push_str(&format!(
            "\n**{env}** (Pareto frontier of bake time vs voxel-light error, {} settings)\n\n",
            sub.len()
        ));
        // The window column only where a window other than none was swept.
        let windows = sub.iter().any(|r| r.window != ShWindow::None);
        let window = |r: &Row| {
            if windows {
                format!(" {} |", r.window.name())
            } else {
                String::new()
            }
        };
        out.push_str(&format!(
            "| transfer | directions | storage | coverage | method |{} bake ms | frame ms (texture / fragment) | light rel. RMSE | max abs | image rel. RMSE |\n|---|---|---|---|---|{}---|---|---|---|---|\n",
            if windows { " window |" } else { "" },
            if windows { "---|" } else { "" },
        ));
        // The setting's cells, shared by both tables.
        let setting = |r: &Row| {
            format!(
                "| {} | {} | {:?} | {:?} | {} |{}",
                form_label(r),
                r.directions,
                r.storage,
                r.coverage,
                method_label(r.method, r.sweep_budget),
                window(r),
            )
        };
        for i in front(&|r| r.bake_ms) {
            let r = sub[i];
            out.push_str(&format!(
                "{} {:.0} | {:.1} / {:.1} | {:.4} | {:.4} | {:.4} |\n",
                setting(r),
                r.bake_ms,
                r.frame_ms,
                r.frame_fragment_ms,
                r.rel_rmse,
                r.max_abs,
                r.image_rel_rmse
            ));
        }
        out.push_str(&format!(
            "\n**{env}** (Pareto frontier of texture-mode frame time vs voxel-light error, with the memory stored)\n\n"
        ));
        out.push_str(&format!(
            "| transfer | directions | storage | coverage | method |{} values / voxel | bytes / voxel | frame ms (texture / fragment) | light rel. RMSE |\n|---|---|---|---|---|{}---|---|---|---|\n",
            if windows { " window |" } else { "" },
            if windows { "---|" } else { "" },
        ));
        for i in front(&|r| r.frame_ms) {
            let r = sub[i];
            out.push_str(&format!(
                "{} {} | {} | {:.1} / {:.1} | {:.4} |\n",
                setting(r),
                r.values_per_voxel,
                r.bytes_per_voxel,
                r.frame_ms,
                r.frame_fragment_ms,
                r.rel_rmse,
            ));
        }
    }
    out
}

/// Reads back what [`csv`] wrote (so plots and tables can be redrawn from a saved sweep). A
/// malformed line is an error naming its line number and field.
pub fn parse_csv(text: &str, origin: &str) -> Result<Vec<Row>> {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    let names: Vec<&str> = header.split(',').collect();
    let col = |name: &str| names.iter().position(|n| *n == name);
    let bad = |line: usize, field: &str, value: &str| Error::SceneField {
        origin: format!("{origin}:{line}"),
        field: field.to_string(),
        value: value.to_string(),
        allowed: "what `furprt accuracy` writes in results.csv".into(),
    };
    let need = [
        "env",
        "bands",
        "directions",
        "storage",
        "coverage",
        "method",
        "sweep_budget",
        "bake_ms",
        "frame_ms",
        "frame_fragment_ms",
        "rel_rmse",
        "max_abs",
        "image_rel_rmse",
    ];
    let mut at = std::collections::HashMap::new();
    for n in need {
        at.insert(n, col(n).ok_or_else(|| bad(1, n, "missing column"))?);
    }
    let window_at = col("window");
    // Older sweeps have no compression columns: their rows are plain.
    let compression_at = ["compression", "clusters", "weights"].map(col);
    let mut rows = vec![];
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let no = i + 2;
        let f: Vec<&str> = line.split(',').collect();
        let get = |n: &str| f.get(at[n]).copied().unwrap_or("");
        let num = |n: &str| -> Result<f64> {
            let v = get(n);
            v.parse::<f64>().map_err(|_| bad(no, n, v))
        };
        let count = |n: &str| -> Result<usize> {
            let v = get(n);
            v.parse::<usize>().map_err(|_| bad(no, n, v))
        };
        let storage = match get("storage") {
            "f16" => Storage::F16,
            "f32" => Storage::F32,
            v => return Err(bad(no, "storage", v)),
        };
        let coverage = match get("coverage") {
            "exact" => CoverageMode::Exact,
            "approximate" => CoverageMode::Approximate,
            v => return Err(bad(no, "coverage", v)),
        };
        let method = match get("method") {
            "sweep" => BakeMethod::Sweep,
            "march" => BakeMethod::March,
            v => return Err(bad(no, "method", v)),
        };
        let window = match window_at.and_then(|c| f.get(c).copied()) {
            None => ShWindow::None,
            Some(w) => ShWindow::from_name(w).ok_or_else(|| bad(no, "window", w))?,
        };
        let opt = |c: Option<usize>, name: &str| -> Result<usize> {
            match c.and_then(|c| f.get(c).copied()) {
                None => Ok(0),
                Some(v) => v.parse::<usize>().map_err(|_| bad(no, name, v)),
            }
        };
        let compression = match compression_at[0].and_then(|c| f.get(c).copied()) {
            None => Compression::None,
            Some(v) => Compression::from_name(v).ok_or_else(|| bad(no, "compression", v))?,
        };
        let (bands, weights) = (count("bands")?, opt(compression_at[2], "weights")?);
        let values = match compression {
            Compression::None => bands * bands,
            Compression::Cpca => weights + 1,
        };
        rows.push(Row {
            env: get("env").to_string(),
            bands,
            directions: count("directions")?,
            storage,
            coverage,
            method,
            sweep_budget: if method == BakeMethod::Sweep {
                num("sweep_budget")?
            } else {
                0.0
            },
            window,
            compression,
            clusters: opt(compression_at[1], "clusters")?,
            weights,
            values_per_voxel: values,
            bytes_per_voxel: super::bytes_per_voxel(values, storage),
            bake_ms: num("bake_ms")?,
            frame_ms: num("frame_ms")?,
            frame_fragment_ms: num("frame_fragment_ms")?,
            rel_rmse: num("rel_rmse")?,
            max_abs: num("max_abs")?,
            image_rel_rmse: num("image_rel_rmse")?,
        });
    }
    Ok(rows)
}
