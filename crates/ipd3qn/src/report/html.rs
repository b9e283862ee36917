//! `report.html`: an output directory as one self-contained page that opens offline (issue
//! #30). It holds
//! - the directory's reports (`REPORT.md`, `USV-BENCH.md`, ...; a directory's own tables,
//!   `comparison.md`, when no report above it already shows them), rendered from Markdown;
//! - every figure, as inline SVG (PNG as a data URI when there is no SVG twin);
//! - every route on a georeferenced chart (`path.geojson` with its `chart.geojson`) on an
//!   interactive Leaflet map: the coastline as the base layer (no tile server), the current as
//!   arrows, the any-angle and least-time references, start and goal, each planner's track
//!   with a popup, and a layer switcher. Routes on the same chart between the same start and
//!   goal in the same current share one map, so `report runs/` puts planners side by side.
//!
//! Leaflet is compiled in from `assets/leaflet/` (see its README); nothing is fetched. The page
//! is a function of the files alone (no clock, sorted walks), so the same directory gives the
//! same bytes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use base64::Engine;
use serde_json::{Value, json};

use crate::Result;
use crate::error::Context;
use crate::output::atomic_write;

const LEAFLET_JS: &str = include_str!("../../assets/leaflet/leaflet.js");
const LEAFLET_CSS: &str = include_str!("../../assets/leaflet/leaflet.css");
const LEAFLET_IMAGES: [(&str, &[u8]); 3] = [
    (
        "images/layers-2x.png",
        include_bytes!("../../assets/leaflet/layers-2x.png"),
    ),
    ("images/layers.png", include_bytes!("../../assets/leaflet/layers.png")),
    (
        "images/marker-icon.png",
        include_bytes!("../../assets/leaflet/marker-icon.png"),
    ),
];

/// The report names the reports it shows first, in this order; other Markdown files follow.
const REPORTS: [&str; 6] = [
    "REPORT.md",
    "TUNING.md",
    "USV-BENCH.md",
    "GENERALIZE.md",
    "PATH-BENCH.md",
    "TRAFFIC-BENCH.md",
];

/// What `report.html` shows, found in a directory.
#[derive(Debug, Default)]
pub struct ReportSummary {
    pub path: PathBuf,
    pub documents: usize,
    pub figures: usize,
    pub maps: usize,
    pub routes: usize,
}

/// Writes `dir/report.html` (atomically) and says what it holds.
pub fn write_report(dir: &Path) -> Result<ReportSummary> {
    if !dir.is_dir() {
        return Err(crate::Error::invalid(
            format!("{}: not a directory", dir.display()),
            "give the output directory of an experiment or a plan (its --out)",
        ));
    }
    let mut files = Vec::new();
    walk(dir, dir, &mut files)?;
    let documents = documents_of(&files);
    let mut embedded = std::collections::BTreeSet::new();
    let mut body = String::new();
    let maps = maps_of(dir, &files)?;
    let routes = maps.iter().map(|m| m["tracks"].as_array().map_or(0, Vec::len)).sum();
    if !maps.is_empty() {
        body += "<section id=\"maps\"><h2>Routes</h2>\n";
        for (i, m) in maps.iter().enumerate() {
            body += &format!(
                "<h3>{}</h3>\n<div class=\"map\" id=\"map-{i}\"></div>\n",
                escape(m["title"].as_str().unwrap_or_default())
            );
        }
        body += "</section>\n";
    }
    for doc in &documents {
        let text = std::fs::read_to_string(dir.join(doc)).with_context(|| format!("{}: cannot read", doc.display()))?;
        body += &format!(
            "<section id=\"{}\">\n<p class=\"file\">{}</p>\n",
            anchor(doc),
            escape(&doc.display().to_string())
        );
        body += &markdown(
            &text,
            dir,
            doc.parent().unwrap_or(Path::new("")),
            &documents,
            &mut embedded,
        )?;
        body += "</section>\n";
    }
    let figures = figures_of(&files, &embedded);
    if !figures.is_empty() {
        body += "<section id=\"figures\"><h2>Figures</h2>\n";
        for f in &figures {
            body += &format!(
                "<figure>{}<figcaption>{}</figcaption></figure>\n",
                figure(dir, f)?,
                escape(&f.display().to_string())
            );
        }
        body += "</section>\n";
    }
    let title = format!(
        "ipd3qn report: {}",
        dir.file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    );
    let page = page(
        &title,
        &contents(&documents, !maps.is_empty(), !figures.is_empty()),
        &body,
        &maps,
    );
    let path = dir.join("report.html");
    atomic_write(&path, page.as_bytes())?;
    Ok(ReportSummary {
        path,
        documents: documents.len(),
        figures: figures.len() + embedded.len(),
        maps: maps.len(),
        routes,
    })
}

/// Every file under `dir`, relative to `base`, sorted; the report itself left out.
fn walk(dir: &Path, base: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the directory", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, base, out)?;
        } else if p.file_name().is_some_and(|n| n != "report.html") {
            out.push(p.strip_prefix(base).unwrap_or(&p).to_path_buf());
        }
    }
    Ok(())
}

/// The Markdown files to show: the reports first (in [`REPORTS`] order, shallow before deep),
/// then tables whose directory no report above it covers.
fn documents_of(files: &[PathBuf]) -> Vec<PathBuf> {
    let md: Vec<&PathBuf> = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "md"))
        .collect();
    let rank = |f: &Path| REPORTS.iter().position(|r| f.file_name().is_some_and(|n| n == *r));
    let mut reports: Vec<&PathBuf> = md.iter().copied().filter(|f| rank(f).is_some()).collect();
    reports.sort_by_key(|f| (f.components().count(), rank(f), f.to_path_buf()));
    let covered = |f: &Path| {
        reports
            .iter()
            .any(|r| f.starts_with(r.parent().unwrap_or(Path::new(""))))
    };
    let mut out: Vec<PathBuf> = reports.iter().map(|f| f.to_path_buf()).collect();
    out.extend(md.into_iter().filter(|f| rank(f).is_none() && !covered(f)).cloned());
    out
}

fn anchor(path: &Path) -> String {
    let s: String = path
        .display()
        .to_string()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    format!("doc-{s}")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A Markdown file as HTML: its images inline, its links to other shown files as anchors.
fn markdown(
    text: &str,
    dir: &Path,
    here: &Path,
    documents: &[PathBuf],
    embedded: &mut std::collections::BTreeSet<PathBuf>,
) -> Result<String> {
    use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};
    let mut events = Vec::new();
    let mut in_image = false;
    for event in Parser::new_ext(text, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Image { dest_url, .. }) => {
                let rel = normalise(&here.join(dest_url.as_ref()));
                let html = if dir.join(&rel).exists() || dir.join(rel.with_extension("svg")).exists() {
                    let shown = svg_twin(dir, &rel);
                    embedded.insert(shown.clone());
                    format!("<figure>{}</figure>", figure(dir, &shown)?)
                } else {
                    format!("<em>(figure {} not found)</em>", escape(&rel.display().to_string()))
                };
                events.push(Event::Html(html.into()));
                in_image = true;
            }
            Event::End(TagEnd::Image) => in_image = false,
            _ if in_image => {}
            Event::Start(Tag::Link {
                link_type,
                dest_url,
                title,
                id,
            }) => {
                let rel = normalise(&here.join(dest_url.as_ref()));
                let dest = match documents.iter().find(|d| **d == rel) {
                    Some(d) => format!("#{}", anchor(d)).into(),
                    None => dest_url,
                };
                events.push(Event::Start(Tag::Link {
                    link_type,
                    dest_url: dest,
                    title,
                    id,
                }));
            }
            e => events.push(e),
        }
    }
    let mut html = String::new();
    pulldown_cmark::html::push_html(&mut html, events.into_iter());
    Ok(html)
}

/// `a/./b/../c` as `a/c`.
fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// The SVG beside a PNG when there is one (the same figure as vectors).
fn svg_twin(dir: &Path, rel: &Path) -> PathBuf {
    let svg = rel.with_extension("svg");
    if dir.join(&svg).exists() {
        svg
    } else {
        rel.to_path_buf()
    }
}

/// The figures not shown by a document: SVGs, and PNGs without an SVG twin.
fn figures_of(files: &[PathBuf], embedded: &std::collections::BTreeSet<PathBuf>) -> Vec<PathBuf> {
    let has = |p: &Path| files.iter().any(|f| f == p);
    files
        .iter()
        .filter(|f| match f.extension().and_then(|e| e.to_str()) {
            Some("svg") => true,
            Some("png") => !has(&f.with_extension("svg")),
            _ => false,
        })
        .filter(|f| !embedded.contains(*f))
        .cloned()
        .collect()
}

/// A figure's markup: the SVG itself, or the PNG as a data URI.
fn figure(dir: &Path, rel: &Path) -> Result<String> {
    let path = dir.join(rel);
    let bytes = std::fs::read(&path).with_context(|| format!("{}: cannot read", path.display()))?;
    if rel.extension().is_some_and(|e| e == "svg") {
        let text = String::from_utf8_lossy(&bytes);
        let start = text.find("<svg").unwrap_or(0);
        return Ok(text[start..].to_string());
    }
    let data = base64::engine::general_purpose::STANDARD.encode(&bytes);
    Ok(format!(
        "<img alt=\"{}\" src=\"data:image/png;base64,{data}\">",
        escape(&rel.display().to_string())
    ))
}

/// The routes' maps: one per chart, start, goal and current, with every track on it.
fn maps_of(dir: &Path, files: &[PathBuf]) -> Result<Vec<Value>> {
    let mut groups: BTreeMap<String, Value> = BTreeMap::new();
    for rel in files
        .iter()
        .filter(|f| f.file_name().is_some_and(|n| n == "path.geojson"))
    {
        let chart_rel = rel.with_file_name("chart.geojson");
        let Ok(chart_text) = std::fs::read_to_string(dir.join(&chart_rel)) else {
            continue;
        };
        let read = |p: &Path| -> Result<Value> {
            let text = std::fs::read_to_string(dir.join(p)).with_context(|| format!("{}: cannot read", p.display()))?;
            serde_json::from_str(&text)
                .map_err(|e| crate::Error::invalid(format!("{}: not GeoJSON: {e}", p.display()), "run the plan again"))
        };
        let route = read(rel)?;
        let chart: Value = serde_json::from_str(&chart_text).map_err(|e| {
            crate::Error::invalid(
                format!("{}: not GeoJSON: {e}", chart_rel.display()),
                "run the plan again",
            )
        })?;
        let features = route["features"].as_array().cloned().unwrap_or_default();
        let role = |f: &Value| f["properties"]["role"].as_str().unwrap_or_default().to_string();
        let references: Vec<Value> = features.iter().filter(|f| role(f) != "route").cloned().collect();
        let shortest = references.iter().find(|f| role(f) == "shortest path");
        let ends = shortest.map_or(Value::Null, |f| {
            let points = f["geometry"]["coordinates"].as_array().cloned().unwrap_or_default();
            json!([points.first(), points.last()])
        });
        let key = format!("{chart_text}{ends}");
        let title = rel.display().to_string();
        let group = groups
            .entry(key)
            .or_insert_with(|| json!({ "title": title, "chart": chart, "references": references, "tracks": [] }));
        for f in features.iter().filter(|f| role(f) == "route") {
            let mut f = f.clone();
            f["properties"]["file"] = json!(rel.display().to_string());
            group["tracks"].as_array_mut().expect("an array").push(f);
        }
    }
    let mut maps: Vec<Value> = groups.into_values().collect();
    for m in &mut maps {
        let source = m["chart"]["features"][0]["properties"]["source"]
            .as_str()
            .unwrap_or("chart")
            .to_string();
        let tracks = m["tracks"].as_array().into_iter().flatten();
        let names: Vec<String> = tracks
            .map(|t| t["properties"]["algorithm"].as_str().unwrap_or("route").to_string())
            .collect();
        m["title"] = json!(format!("{source}: {}", names.join(", ")));
    }
    maps.sort_by(|a, b| a["title"].as_str().cmp(&b["title"].as_str()));
    Ok(maps)
}

fn contents(documents: &[PathBuf], maps: bool, figures: bool) -> String {
    let mut items = Vec::new();
    if maps {
        items.push("<li><a href=\"#maps\">Routes</a></li>".to_string());
    }
    for d in documents {
        items.push(format!(
            "<li><a href=\"#{}\">{}</a></li>",
            anchor(d),
            escape(&d.display().to_string())
        ));
    }
    if figures {
        items.push("<li><a href=\"#figures\">Figures</a></li>".to_string());
    }
    format!("<nav><ul>{}</ul></nav>", items.join(""))
}

fn leaflet_css() -> String {
    let mut css = LEAFLET_CSS.to_string();
    for (name, bytes) in LEAFLET_IMAGES {
        let data = base64::engine::general_purpose::STANDARD.encode(bytes);
        css = css.replace(&format!("url({name})"), &format!("url(data:image/png;base64,{data})"));
    }
    css
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em auto;max-width:1100px;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:0.5em 0;font-size:0.9em}td,th{border:1px solid #ccc;padding:2px 6px}\
th{background:#f0f0f0}figure{margin:1em 0}figure svg,figure img{max-width:100%;height:auto}\
figcaption,.file{color:#666;font-size:0.85em}.map{height:560px;border:1px solid #999;background:#dcebf7}\
nav ul{columns:2;font-size:0.9em}section{border-top:1px solid #ddd;margin-top:1.5em}";

/// Draws each map from `MAPS`; records errors, vector layers and resource loads on the page
/// (`data-*` attributes) for the browser test.
const SCRIPT: &str = r#"
window.addEventListener('error', function (e) {
  document.body.dataset.errors = (document.body.dataset.errors || '') + e.message + '\n';
});
var colours = ['#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];
function fmt(v, unit) { return v === null || v === undefined ? 'n/a' : (typeof v === 'number' ? v.toFixed(unit === '' ? 3 : 0) + unit : v); }
function popup(p) {
  var rows = [['planner', p.algorithm], ['reached goal', p.reached_goal], ['end', p.end_reason],
    ['length', fmt(p.length_m, ' m')], ['time', fmt(p.time_s, ' s')], ['length ratio', fmt(p.length_ratio, '')],
    ['time ratio', fmt(p.time_ratio, '')], ['file', p.file]];
  return '<table>' + rows.filter(function (r) { return r[1] !== undefined; }).map(function (r) {
    return '<tr><th>' + r[0] + '</th><td>' + r[1] + '</td></tr>'; }).join('') + '</table>';
}
MAPS.forEach(function (m, i) {
  var el = document.getElementById('map-' + i);
  var map = L.map(el, { attributionControl: false, zoomSnap: 0.25 });
  var role = function (r) { return m.chart.features.filter(function (f) { return f.properties.role === r; }); };
  var box = L.geoJSON(role('chart'), { style: { color: '#555', weight: 1, fill: false } }).addTo(map);
  var overlays = {};
  overlays['Coastline'] = L.geoJSON(role('land'), { style: { color: '#8a7a50', weight: 1, fillColor: '#cdbe96', fillOpacity: 1 } }).addTo(map);
  if (role('current').length) {
    overlays['Current'] = L.geoJSON(role('current'), { style: { color: '#6464c8', weight: 1.5 },
      onEachFeature: function (f, l) { l.bindPopup('current ' + f.properties.speed_mps + ' m/s toward ' + f.properties.toward_deg + '°'); } }).addTo(map);
  }
  m.references.forEach(function (f) {
    var dash = f.properties.role === 'shortest path' ? '8 6' : '2 5';
    overlays[f.properties.role] = L.geoJSON(f, { style: { color: '#333', weight: 2, dashArray: dash } })
      .bindPopup(f.properties.role + ': ' + fmt(f.properties.length_m, ' m') + (f.properties.time_s ? ', ' + fmt(f.properties.time_s, ' s') : '') + '<br>' + (f.properties.method || '')).addTo(map);
  });
  m.tracks.forEach(function (f, k) {
    var name = '<span style="color:' + colours[k % colours.length] + '">&#9632;</span> ' + (f.properties.algorithm || 'route');
    overlays[name] = L.geoJSON(f, { style: { color: colours[k % colours.length], weight: 3 } }).bindPopup(popup(f.properties)).addTo(map);
  });
  var line = (m.references[0] || m.tracks[0]).geometry.coordinates;
  var ends = L.layerGroup([
    L.circleMarker([line[0][1], line[0][0]], { radius: 6, color: '#000', fillColor: '#2ca02c', fillOpacity: 1 }).bindPopup('start'),
    L.circleMarker([line[line.length - 1][1], line[line.length - 1][0]], { radius: 6, color: '#000', fillColor: '#d62728', fillOpacity: 1 }).bindPopup('goal')
  ]).addTo(map);
  overlays['Start and goal'] = ends;
  L.control.layers(null, overlays, { collapsed: false }).addTo(map);
  L.control.scale({ imperial: false }).addTo(map);
  map.fitBounds(box.getBounds());
  var n = 0;
  map.eachLayer(function (l) { if (l instanceof L.Path) { n += 1; } });
  el.dataset.vectorLayers = n;
});
document.body.dataset.resources = performance.getEntriesByType('resource').length;
document.body.dataset.ready = 'yes';
"#;

fn page(title: &str, contents: &str, body: &str, maps: &[Value]) -> String {
    let maps_json = serde_json::to_string(maps)
        .unwrap_or_else(|_| "[]".into())
        .replace("</", "<\\/");
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{t}</title>\n\
         <style>\n{css}\n</style>\n<style>{STYLE}</style>\n<script>\n{LEAFLET_JS}\n</script>\n</head>\n<body>\n\
         <h1>{t}</h1>\n<p class=\"file\">Made by ipd3qn {v} from the files of this directory; it opens offline.</p>\n\
         {contents}\n{body}<script>\nvar MAPS = {maps_json};\n{SCRIPT}</script>\n</body>\n</html>\n",
        t = escape(title),
        css = leaflet_css(),
        v = env!("CARGO_PKG_VERSION"),
    )
}
