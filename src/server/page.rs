//! The page at `/`: the semantic-map picture, its legend, the rooms and a query box; and the
//! pictures it shows.

use super::{AppState, Handled, HttpError};
use crate::sparql::Dataset;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

pub(super) async fn page(State(state): State<Arc<AppState>>) -> Response {
    ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], state.page.clone()).into_response()
}

pub(super) async fn picture(State(state): State<Arc<AppState>>) -> Handled {
    match &state.picture {
        Some(svg) => Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg.clone()).into_response()),
        None => Err(HttpError(StatusCode::NOT_FOUND, "this dataset did not come from a `semmap run` folder".into())),
    }
}

pub(super) async fn rooms_picture(State(state): State<Arc<AppState>>) -> Handled {
    match &state.rooms {
        Some(png) => Ok(([(header::CONTENT_TYPE, "image/png")], png.clone()).into_response()),
        None => Err(HttpError(StatusCode::NOT_FOUND, "this dataset has no rooms (its rule file makes none)".into())),
    }
}

/// The legend of a `semmap run` folder, from its labels.json and summary.json.
pub(super) fn legend_html(dir: &std::path::Path) -> String {
    let read =
        |f: &str| -> Option<serde_json::Value> { serde_json::from_slice(&std::fs::read(dir.join(f)).ok()?).ok() };
    match (read("labels.json"), read("summary.json")) {
        (Some(labels), Some(summary)) => crate::products::legend_html(&labels, &summary),
        _ => String::new(),
    }
}

const DEFAULT_QUERY: &str = "PREFIX sm: <https://w3id.org/semmap#>
# Faces and area per label
SELECT ?label (COUNT(?face) AS ?faces) (ROUND(SUM(?area)) AS ?area_m2)
WHERE { ?face sm:hasLabel ?l ; sm:area ?area . ?l <http://www.w3.org/2000/01/rdf-schema#label> ?label }
GROUP BY ?label ORDER BY DESC(?area_m2)";

pub(super) fn page_html(dataset: &Dataset, picture: bool, rooms: bool, legend: &str, updates: bool) -> String {
    let mut img = if picture { "<img src=\"semantic-map.svg\" alt=\"the semantic map\">" } else { "" }.to_string();
    if rooms {
        img.push_str("<br><img src=\"rooms-map.png\" alt=\"the rooms and their doors\">");
    }
    format!(
        r##"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>semmap — {source}</title>
<style>
body {{ font: 14px system-ui, sans-serif; margin: 1.5em; color: #222 }}
main {{ display: flex; gap: 2em; flex-wrap: wrap }}
img {{ max-width: 60vw; max-height: 80vh; border: 1px solid #ccc }}
.legend {{ list-style: none; padding: 0 }} .swatch {{ display: inline-block; width: 1em; height: 1em; margin-right: .5em; vertical-align: middle }}
textarea {{ width: 38em; height: 12em; font: 13px monospace }}
table {{ border-collapse: collapse; margin-top: 1em }} td, th {{ border: 1px solid #ccc; padding: 2px 6px; font: 12px monospace }}
#status.error {{ color: #b00 }}
</style></head>
<body>
<h1>semmap</h1>
<p>{quads} quads from <code>{source}</code>. SPARQL 1.1 endpoint: <code>/query</code>{update}, graphs at <code>/store</code>. The default graph is the union of all graphs.</p>
<main>
<section>{img}{legend}</section>
<section>
<form id="form"><textarea id="query" name="query" spellcheck="false">{query}</textarea><br>
<button type="submit" id="run">Run query</button> <span id="status"></span></form>
<div id="results"></div>
</section>
</main>
<script>
const form = document.getElementById('form'), box = document.getElementById('query');
const status = document.getElementById('status'), out = document.getElementById('results');
function cell(b) {{ return b === undefined ? '' : b.value; }}
async function run() {{
  status.textContent = 'running…'; status.className = ''; out.innerHTML = '';
  const t = performance.now();
  try {{
    const r = await fetch('query', {{ method: 'POST', body: box.value,
      headers: {{ 'Content-Type': 'application/sparql-query', 'Accept': 'application/sparql-results+json, text/turtle;q=0.9' }} }});
    const text = await r.text();
    if (!r.ok) {{ throw new Error(r.status + ': ' + text); }}
    if ((r.headers.get('Content-Type') || '').includes('json')) {{
      const j = JSON.parse(text);
      const table = document.createElement('table');
      if ('boolean' in j) {{ table.insertRow().insertCell().textContent = String(j.boolean); }}
      else {{
        const head = table.createTHead().insertRow();
        for (const v of j.head.vars) {{ const th = document.createElement('th'); th.textContent = v; head.appendChild(th); }}
        const body = table.createTBody();
        for (const b of j.results.bindings) {{ const row = body.insertRow(); for (const v of j.head.vars) row.insertCell().textContent = cell(b[v]); }}
        const n = j.results.bindings.length;
        status.textContent = n + (n === 1 ? ' row' : ' rows');
      }}
      out.appendChild(table);
    }} else {{ const pre = document.createElement('pre'); pre.textContent = text; out.appendChild(pre); status.textContent = ''; }}
    status.textContent += ' (' + Math.round(performance.now() - t) + ' ms)';
    out.dataset.done = 'yes';
  }} catch (e) {{ status.textContent = e.message; status.className = 'error'; out.dataset.done = 'error'; }}
}}
form.addEventListener('submit', e => {{ e.preventDefault(); history.replaceState(null, '', '?query=' + encodeURIComponent(box.value)); run(); }});
const given = new URLSearchParams(location.search).get('query');
if (given !== null) {{ box.value = given; run(); }}
</script>
</body></html>
"##,
        source = crate::products::escape_html(&dataset.source.display().to_string()),
        quads = dataset.quads,
        update = if updates { ", <code>/update</code> (bearer token)" } else { "" },
        query = crate::products::escape_html(DEFAULT_QUERY),
    )
}
