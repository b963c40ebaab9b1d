//! What a study writes: `runs.csv`, `points.csv`, `study.json` and one self-contained HTML
//! report (plots inlined as SVG, no external files, no scripts).

use std::fmt::Write as _;
use std::path::Path;

use repose_lab::stats::TTest;

use super::analysis::{PointStats, experiment_label};
use super::file::display_value;
use super::format::{interval, sig, sig_or, toml_to_json};
use super::plan::Point;
use super::runner::RunResult;

/// A CSV field, quoted when it needs to be.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_line(fields: &[String]) -> String {
    let mut line = fields
        .iter()
        .map(|f| csv_field(f))
        .collect::<Vec<_>>()
        .join(",");
    line.push('\n');
    line
}

/// The names of every parameter of `points`, in order of first appearance.
pub fn parameter_names(points: &[Point]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for p in points {
        for (n, _) in &p.values {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    names
}

fn value_of(point: &Point, name: &str) -> String {
    point
        .values
        .iter()
        .find(|(n, _)| n == name)
        .map_or(String::new(), |(_, v)| display_value(v))
}

/// A value as people read it: floats to six significant digits.
fn short_of(point: &Point, name: &str) -> String {
    point
        .values
        .iter()
        .find(|(n, _)| n == name)
        .map_or(String::new(), |(_, v)| super::file::short_value(v))
}

fn num(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// `runs.csv`: one row per run (finished or not yet).
pub fn runs_csv(
    points: &[Point],
    results: &[Option<RunResult>],
    runs: &[super::plan::Run],
) -> String {
    let names = parameter_names(points);
    let mut header: Vec<String> = ["run", "stage", "point", "repeat", "seed"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    header.extend(names.iter().cloned());
    header.extend(
        ["status", "response", "wall_time_s", "reused", "detail"]
            .iter()
            .map(|s| s.to_string()),
    );
    let mut out = csv_line(&header);
    for (run, result) in runs.iter().zip(results) {
        let point = &points[run.point];
        let mut row = vec![
            run.id.clone(),
            point.stage.clone(),
            point.index.to_string(),
            run.repeat.to_string(),
            run.seed.to_string(),
        ];
        row.extend(names.iter().map(|n| value_of(point, n)));
        match result {
            Some(r) => row.extend([
                r.status.word().to_string(),
                num(r.response),
                format!("{:.3}", r.wall_time),
                r.reused.to_string(),
                r.detail.clone(),
            ]),
            None => row.extend([
                "pending".to_string(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ]),
        }
        out.push_str(&csv_line(&row));
    }
    out
}

fn test_cells(t: &Option<Result<TTest, String>>, alpha: f64) -> [String; 4] {
    match t {
        Some(Ok(t)) => [
            format!("{}", t.t),
            format!("{}", t.df),
            format!("{}", t.p_two_sided),
            t.significant(alpha).to_string(),
        ],
        _ => Default::default(),
    }
}

/// `points.csv`: one row per point with n, mean, SD, CV, the 95 % interval, the experiment and
/// both t-tests.
pub fn points_csv(stats: &[PointStats], alpha: f64) -> String {
    let points: Vec<Point> = stats.iter().map(|s| s.point.clone()).collect();
    let names = parameter_names(&points);
    let mut header: Vec<String> = vec!["point".into(), "stage".into()];
    header.extend(names.iter().cloned());
    header.extend(
        [
            "runs",
            "n",
            "mean",
            "sd",
            "cv",
            "se",
            "ci95_lower",
            "ci95_upper",
            "experiment_mean",
            "experiment_sd",
            "experiment_n",
            "difference",
            "welch_t",
            "welch_df",
            "welch_p",
            "welch_significant",
            "student_t",
            "student_df",
            "student_p",
            "student_significant",
            "note",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let mut out = csv_line(&header);
    for s in stats {
        let mut row = vec![s.point.id(), s.point.stage.clone()];
        row.extend(names.iter().map(|n| value_of(&s.point, n)));
        let sample = s.sample.as_ref();
        row.extend([
            s.runs.to_string(),
            s.responses.len().to_string(),
            num(s.mean),
            num(sample.map(|x| x.sd)),
            num(sample.map(|x| x.coefficient_of_variation)),
            num(sample.map(|x| x.standard_error)),
            num(sample.map(|x| x.confidence_95.lower)),
            num(sample.map(|x| x.confidence_95.upper)),
        ]);
        let e = s.experiment();
        row.extend([
            num(e.map(|e| e.mean)),
            num(e.and_then(|e| e.sd)),
            e.and_then(|e| e.n).map_or(String::new(), |n| n.to_string()),
            num(e.and_then(|e| s.mean.map(|m| m - e.mean))),
        ]);
        row.extend(test_cells(&s.welch, alpha));
        row.extend(test_cells(&s.student, alpha));
        row.push(s.note.clone());
        out.push_str(&csv_line(&row));
    }
    out
}

/// A point's statistics as JSON.
pub fn point_json(s: &PointStats, alpha: f64) -> serde_json::Value {
    let test = |t: &Option<Result<TTest, String>>| match t {
        Some(Ok(t)) => serde_json::json!({
            "t": t.t, "df": t.df, "p": t.p_two_sided, "difference": t.difference,
            "standard_error": t.standard_error, "significant": t.significant(alpha),
        }),
        Some(Err(e)) => serde_json::json!({ "error": e }),
        None => serde_json::Value::Null,
    };
    serde_json::json!({
        "point": s.point.index,
        "id": s.point.id(),
        "stage": s.point.stage,
        "parameters": s.point.values.iter()
            .map(|(n, v)| (n.clone(), toml_to_json(v)))
            .collect::<serde_json::Map<_, _>>(),
        "runs": s.runs,
        "responses": s.responses,
        "n": s.responses.len(),
        "mean": s.mean,
        "sd": s.sample.map(|x| x.sd),
        "cv": s.sample.map(|x| x.coefficient_of_variation),
        "se": s.sample.map(|x| x.standard_error),
        "ci95": s.sample.map(|x| [x.confidence_95.lower, x.confidence_95.upper]),
        "experiment": s.experiment().map(|e| serde_json::json!({
            "mean": e.mean, "sd": e.sd, "n": e.n, "tolerance": e.tolerance, "source": e.source,
        })),
        "welch": test(&s.welch),
        "student": test(&s.student),
        "note": s.note,
    })
}

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A self-contained HTML document, built section by section.
pub struct Html {
    body: String,
    title: String,
}

impl Html {
    /// A document with this title.
    pub fn new(title: &str) -> Html {
        let mut h = Html {
            body: String::new(),
            title: title.to_string(),
        };
        let _ = writeln!(h.body, "<h1>{}</h1>", escape(title));
        h
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
    }

    /// A paragraph of text.
    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
    }

    /// A paragraph marked as a warning.
    pub fn warning(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p class=\"warn\">{}</p>", escape(text));
    }

    /// A two-column table of facts.
    pub fn facts(&mut self, rows: &[(&str, String)]) {
        self.body.push_str("<table class=\"facts\">\n");
        for (k, v) in rows {
            let _ = writeln!(
                self.body,
                "<tr><th>{}</th><td>{}</td></tr>",
                escape(k),
                escape(v)
            );
        }
        self.body.push_str("</table>\n");
    }

    /// A table with a header row; `bad` marks rows to highlight.
    pub fn table(&mut self, header: &[String], rows: &[(Vec<String>, bool)]) {
        self.body.push_str("<div class=\"wide\"><table>\n<tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr>\n");
        for (row, bad) in rows {
            self.body
                .push_str(if *bad { "<tr class=\"bad\">" } else { "<tr>" });
            for c in row {
                let _ = write!(self.body, "<td>{}</td>", escape(c));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table></div>\n");
    }

    /// An SVG document inlined as a figure.
    pub fn figure(&mut self, svg: &str, caption: &str) {
        let start = svg.find("<svg").unwrap_or(0);
        let _ = writeln!(
            self.body,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            &svg[start..],
            escape(caption)
        );
    }

    /// Preformatted text, folded away under a summary line.
    pub fn details(&mut self, summary: &str, text: &str) {
        let _ = writeln!(
            self.body,
            "<details><summary>{}</summary><pre>{}</pre></details>",
            escape(summary),
            escape(text)
        );
    }

    /// The document.
    pub fn finish(&self) -> String {
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <title>{}</title>\n<style>\n{}\n</style>\n</head>\n<body>\n{}</body>\n</html>\n",
            escape(&self.title),
            STYLE,
            self.body
        )
    }
}

const STYLE: &str = "body { font-family: 'DejaVu Sans', Arial, sans-serif; margin: 2em auto; \
max-width: 1100px; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; overflow-wrap: anywhere; }
th { background: #f0f0f0; } table.facts th, table.facts td { text-align: left; }
td:last-child { text-align: left; }
tr.bad td { background: #fde8e8; }
div.wide { overflow-x: auto; }
figure { margin: 1em 0; } figure svg { max-width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: #555; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
p.warn { background: #fff4d6; padding: 0.4em 0.6em; }";

fn test_text(t: &Option<Result<TTest, String>>, alpha: f64) -> [String; 2] {
    match t {
        Some(Ok(t)) => [
            format!("t = {}, ν = {:.1}", sig(t.t), t.df),
            format!(
                "{}{}",
                sig(t.p_two_sided),
                if t.significant(alpha) {
                    " (significant)"
                } else {
                    ""
                }
            ),
        ],
        Some(Err(e)) => [e.clone(), String::new()],
        None => ["–".into(), "–".into()],
    }
}

/// The table of points: statistics, experiment, both t-tests.
pub fn points_table(html: &mut Html, stats: &[PointStats], alpha: f64) {
    let points: Vec<Point> = stats.iter().map(|s| s.point.clone()).collect();
    let names = parameter_names(&points);
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(names.iter().cloned());
    header.extend(
        [
            "n (of runs)",
            "mean",
            "SD",
            "CV",
            "95 % CI",
            "experiment",
            "Welch",
            "p (Welch)",
            "Student (pooled)",
            "p (Student)",
            "note",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let rows: Vec<(Vec<String>, bool)> = stats
        .iter()
        .map(|s| {
            let mut row = vec![s.point.id()];
            row.extend(names.iter().map(|n| short_of(&s.point, n)));
            let sample = s.sample.as_ref();
            row.push(format!("{} ({})", s.responses.len(), s.runs));
            row.push(sig_or(s.mean, "–"));
            row.push(sig_or(sample.map(|x| x.sd), "–"));
            row.push(sample.map_or("–".into(), |x| {
                format!("{:.2} %", 100.0 * x.coefficient_of_variation)
            }));
            row.push(sample.map_or("–".into(), |x| {
                interval(x.confidence_95.lower, x.confidence_95.upper)
            }));
            row.push(s.experiment().map_or("–".into(), experiment_label));
            row.extend(test_text(&s.welch, alpha));
            row.extend(test_text(&s.student, alpha));
            row.push(s.note.clone());
            let bad = [&s.welch, &s.student]
                .iter()
                .any(|t| matches!(t, Some(Ok(t)) if t.significant(alpha)))
                || s.responses.len() < s.runs;
            (row, bad)
        })
        .collect();
    html.table(&header, &rows);
}

/// The table of runs: parameters, seed, status, response, wall time.
pub fn runs_table(html: &mut Html, points: &[Point], results: &[RunResult], response: &str) {
    let names = parameter_names(points);
    let mut header: Vec<String> = vec!["run".into(), "stage".into()];
    header.extend(names.iter().cloned());
    header.extend(
        ["seed", "status", response, "wall time", "version", "detail"]
            .iter()
            .map(|s| s.to_string()),
    );
    let rows: Vec<(Vec<String>, bool)> = results
        .iter()
        .map(|r| {
            let point = &points[r.run.point];
            let mut row = vec![r.run.id.clone(), point.stage.clone()];
            row.extend(names.iter().map(|n| short_of(point, n)));
            row.extend([
                r.run.seed.to_string(),
                format!(
                    "{}{}",
                    r.status.word(),
                    if r.reused { " (earlier)" } else { "" }
                ),
                sig_or(r.response, "–"),
                super::plan::duration_words(r.wall_time),
                r.version.clone(),
                r.detail.clone(),
            ]);
            (row, r.status != super::runner::RunStatus::Ok)
        })
        .collect();
    html.table(&header, &rows);
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    use anyhow::Context;
    use std::io::Write;
    crate::output::write_atomic(path, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("writing {}", path.display()))
}

/// The current time in UTC, `2026-12-13 16:05:09 UTC` (from the system clock; the civil date
/// by Howard Hinnant's days-from-civil inverse).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rest / 3600,
        rest % 3600 / 60,
        rest % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("0.2"), "0.2");
        assert_eq!(csv_field("a, b"), "\"a, b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
    }

    #[test]
    fn html_escapes_and_is_one_document() {
        let mut h = Html::new("a <b> & c");
        h.paragraph("x < y");
        h.figure("<?xml version=\"1.0\"?><svg width=\"1\"></svg>", "cap");
        let doc = h.finish();
        assert!(doc.starts_with("<!DOCTYPE html>"));
        assert!(doc.contains("a &lt;b&gt; &amp; c") && doc.contains("x &lt; y"));
        assert!(doc.contains("<figure><svg width") && !doc.contains("<?xml"));
    }

    #[test]
    fn utc_now_has_the_shape_of_a_date() {
        let t = utc_now();
        assert_eq!(t.len(), 23, "{t}");
        assert!(t.ends_with(" UTC") && t.starts_with("20"), "{t}");
    }
}
