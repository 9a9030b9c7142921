//! `boundary.html`: one self-contained file with a rotatable 3D view of the boundary surface
//! and points, coloured by any column. It needs no network and no server (open it from disk):
//! three.js r147 and its OrbitControls (MIT, `vendor/three/`, see its PROVENANCE.md) are
//! inlined, and so is the data, as JSON.
//!
//! Mouse: left drag rotates, wheel zooms, right drag pans. Axes: x red, y green, z blue.

use super::atomic::write_atomic;
use crate::error::{Error, Result};
use nalgebra::Vector3;
use serde::Serialize;
use std::path::Path;

const THREE: &str = include_str!("../../vendor/three/three.min.js");
const ORBIT: &str = include_str!("../../vendor/three/OrbitControls.js");
const THREE_LICENSE: &str = include_str!("../../vendor/three/LICENSE");

/// A column the points can be coloured by.
#[derive(Debug, Clone, Serialize)]
pub struct Column {
    /// Name shown in the menu (e.g. `distance (mm)`).
    pub name: String,
    /// One value per point.
    pub values: Vec<f64>,
    /// For categorical columns: the name of each value 0, 1, 2, … (drawn in fixed colours
    /// instead of a colour ramp).
    pub categories: Option<Vec<String>>,
}

/// What the viewer shows.
#[derive(Debug, Clone, Serialize)]
pub struct ViewerData {
    /// Title (the page title and the panel's heading).
    pub title: String,
    /// Lines of text shown under the menu (e.g. volume and area).
    pub info: Vec<String>,
    /// Points (m).
    #[serde(skip)]
    pub points: Vec<Vector3<f64>>,
    /// Colouring columns, one value per point each.
    pub columns: Vec<Column>,
    /// Surface triangles (indices into `points`).
    pub triangles: Vec<[usize; 3]>,
    /// Per triangle: folded (faces inwards; drawn red when that option is on).
    pub folded: Vec<bool>,
}

#[derive(Serialize)]
struct Payload<'a> {
    #[serde(flatten)]
    data: &'a ViewerData,
    /// Coordinates in mm, flattened (x0, y0, z0, x1, …), rounded to 1 nm.
    xyz: Vec<f64>,
}

/// Write `data` as a self-contained HTML viewer.
pub fn write_viewer(path: &Path, data: &ViewerData) -> Result<()> {
    let n = data.points.len();
    if n == 0 {
        return Err(Error::InvalidArgument("viewer: no points to show".into()));
    }
    if data.points.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(Error::InvalidArgument(
            "viewer: a point has a non-finite coordinate".into(),
        ));
    }
    if let Some(c) = data.columns.iter().find(|c| c.values.len() != n) {
        return Err(Error::InvalidArgument(format!(
            "viewer: column `{}` has {} values for {n} points",
            c.name,
            c.values.len()
        )));
    }
    if data.triangles.iter().flatten().any(|&v| v >= n) || data.folded.len() != data.triangles.len()
    {
        return Err(Error::InvalidArgument(
            "viewer: triangles must index the points and have one fold flag each".into(),
        ));
    }
    let xyz = data
        .points
        .iter()
        .flat_map(|p| {
            p.iter()
                .map(|c| (c * 1e9).round() / 1e6)
                .collect::<Vec<_>>()
        })
        .collect();
    let mut json = serde_json::to_string(&Payload { data, xyz }).map_err(|e| {
        Error::internal(
            format!("viewer: {e}"),
            "the viewer data to serialize as JSON",
        )
    })?;
    // Data inside a <script> element must not close it.
    json = json.replace("</", "<\\/");
    let title = html_escape(&data.title);
    write_atomic(path, |w| {
        write!(
            w,
            "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{title}</title>\n{STYLE}</head>\n<body>\n"
        )?;
        writeln!(w, "{}", PANEL.replace("{title}", &title))?;
        writeln!(
            w,
            "<!-- three.js r147, vendor/three/LICENSE:\n{THREE_LICENSE}-->"
        )?;
        writeln!(w, "<script>{THREE}</script>")?;
        writeln!(w, "<script>{ORBIT}</script>")?;
        writeln!(w, "<script>const DATA = {json};</script>")?;
        writeln!(w, "<script>{APP}</script>\n</body></html>")
    })
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = r#"<style>
body { margin: 0; overflow: hidden; font: 13px sans-serif; background: #fff; }
#panel { position: absolute; top: 8px; left: 8px; background: rgba(255,255,255,0.88);
  padding: 8px 10px; border: 1px solid #ccc; border-radius: 4px; max-width: 380px; }
#panel pre { margin: 6px 0 0 0; font: 12px monospace; white-space: pre-wrap; }
#ramp { height: 10px; margin: 4px 0 0 0; border: 1px solid #999; }
#legend span { display: inline-block; margin-right: 8px; }
#legend i { display: inline-block; width: 10px; height: 10px; margin-right: 3px; }
</style>
"#;

const PANEL: &str = r#"<div id="panel"><b>{title}</b><br>
colour by <select id="column"></select>
<label><input type="checkbox" id="surface" checked>surface</label>
<label><input type="checkbox" id="edges">edges</label>
<label><input type="checkbox" id="points" checked>points</label>
<label><input type="checkbox" id="folds" checked>folded triangles in red</label>
<div id="legend"></div><pre id="info"></pre>
<small>drag: rotate, wheel: zoom, right drag: pan; axes x red, y green, z blue</small></div>"#;

const APP: &str = r#"
(function () {
  const D = DATA, n = D.xyz.length / 3;
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < n; i++) for (let k = 0; k < 3; k++) {
    lo[k] = Math.min(lo[k], D.xyz[3 * i + k]); hi[k] = Math.max(hi[k], D.xyz[3 * i + k]);
  }
  const c = lo.map((l, k) => (l + hi[k]) / 2);
  const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-6);
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(window.innerWidth, window.innerHeight);
  document.body.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xffffff);
  const camera = new THREE.PerspectiveCamera(30, window.innerWidth / window.innerHeight,
    size / 100, size * 100);
  camera.up.set(0, 0, 1);
  camera.position.set(c[0] + 1.3 * size, c[1] - 1.8 * size, c[2] + 0.9 * size);
  scene.add(camera);
  scene.add(new THREE.AmbientLight(0xffffff, 0.45));
  const light = new THREE.DirectionalLight(0xffffff, 0.75);
  light.position.set(0.3, 0.5, 1);
  camera.add(light);
  const axes = new THREE.AxesHelper(0.25 * size);
  axes.position.set(lo[0], lo[1], lo[2]);
  scene.add(axes);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.target.set(c[0], c[1], c[2]);
  controls.update();

  // Viridis-like ramp and fixed colours for categories.
  const stops = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  const cat = [[30, 160, 60], [240, 150, 20], [220, 30, 30], [40, 90, 220], [150, 60, 200]];
  function ramp(t) {
    t = Math.min(1, Math.max(0, t)) * (stops.length - 1);
    const i = Math.min(stops.length - 2, Math.floor(t)), f = t - i;
    return stops[i].map((a, k) => (a + (stops[i + 1][k] - a) * f) / 255);
  }
  function colours(col) {
    const v = col.values, out = new Float32Array(3 * n);
    let a = Infinity, b = -Infinity;
    for (const x of v) { a = Math.min(a, x); b = Math.max(b, x); }
    for (let i = 0; i < n; i++) {
      const rgb = col.categories ? cat[Math.round(v[i]) % cat.length].map(x => x / 255)
        : ramp(b > a ? (v[i] - a) / (b - a) : 0.5);
      out.set(rgb, 3 * i);
    }
    return { rgb: out, lo: a, hi: b };
  }

  const pos = new Float32Array(D.xyz);
  const pointGeo = new THREE.BufferGeometry();
  pointGeo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  const pointObj = new THREE.Points(pointGeo,
    new THREE.PointsMaterial({ size: 4, sizeAttenuation: false, vertexColors: true }));
  scene.add(pointObj);

  // The surface: one corner per triangle vertex, so folded triangles can be coloured apart.
  const nt = D.triangles.length;
  const triPos = new Float32Array(9 * nt);
  D.triangles.forEach((t, j) => t.forEach((v, k) => triPos.set(pos.subarray(3 * v, 3 * v + 3), 9 * j + 3 * k)));
  const surfGeo = new THREE.BufferGeometry();
  surfGeo.setAttribute('position', new THREE.BufferAttribute(triPos, 3));
  surfGeo.computeVertexNormals();
  const surfObj = new THREE.Mesh(surfGeo, new THREE.MeshPhongMaterial({
    vertexColors: true, side: THREE.DoubleSide, flatShading: true, shininess: 20,
    polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
  scene.add(surfObj);
  const edgeObj = new THREE.LineSegments(new THREE.WireframeGeometry(surfGeo),
    new THREE.LineBasicMaterial({ color: 0x333333, transparent: true, opacity: 0.35 }));
  edgeObj.visible = false;
  scene.add(edgeObj);

  const sel = document.getElementById('column');
  D.columns.forEach((col, i) => { const o = document.createElement('option'); o.value = i; o.textContent = col.name; sel.appendChild(o); });
  document.getElementById('info').textContent = D.info.join('\n');
  function render() { renderer.render(scene, camera); }
  function recolour() {
    const col = D.columns[+sel.value], cs = colours(col);
    pointGeo.setAttribute('color', new THREE.BufferAttribute(cs.rgb, 3));
    const tc = new Float32Array(9 * nt), red = [0.85, 0.1, 0.1];
    const showFolds = document.getElementById('folds').checked;
    D.triangles.forEach((t, j) => t.forEach((v, k) =>
      tc.set(showFolds && D.folded[j] ? red : cs.rgb.subarray(3 * v, 3 * v + 3), 9 * j + 3 * k)));
    surfGeo.setAttribute('color', new THREE.BufferAttribute(tc, 3));
    const leg = document.getElementById('legend');
    if (col.categories) {
      leg.innerHTML = col.categories.map((name, i) =>
        '<span><i style="background:rgb(' + cat[i % cat.length].join(',') + ')"></i>' + name + '</span>').join('');
    } else {
      const css = stops.map(s => 'rgb(' + s.join(',') + ')').join(',');
      leg.innerHTML = '<div id="ramp" style="background:linear-gradient(to right,' + css + ')"></div>' +
        cs.lo.toPrecision(4) + ' … ' + cs.hi.toPrecision(4);
    }
    render();
  }
  sel.addEventListener('change', recolour);
  document.getElementById('folds').addEventListener('change', recolour);
  for (const [id, obj] of [['surface', surfObj], ['edges', edgeObj], ['points', pointObj]]) {
    document.getElementById(id).addEventListener('change', e => { obj.visible = e.target.checked; render(); });
  }
  controls.addEventListener('change', render);
  window.addEventListener('resize', () => {
    camera.aspect = window.innerWidth / window.innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(window.innerWidth, window.innerHeight);
    render();
  });
  recolour();
})();
"#;
