// Scenes the page can create a session from. The coordinator serves only webui/, so the scene is
// bundled here as a module rather than fetched from scenes/.
// IMPORTANT: keep `observedSphere` equal to scenes/observed-sphere.json (as JSON);
// tests/browser/observer_logic_test.mjs compares the two.

/// The main job's scene: two actors and a viewer on the unit sphere, observed in a browser.
export const observedSphere = {
  "name": "observed-sphere",
  "description": "The main job's scene: two actors share the unit sphere at level 6 (8,194 nodes, loose coupling at 30 Hz) and a viewer renders it for observers in a browser, subdivided up to level 8 as the view needs. Two scripted pokes, one near each actor, repeat the first seconds' motion; clicks on the picture add more.",
  "geometry": { "source": "sphere", "level": 6 },
  "levels": { "physics": 6, "render": 8 },
  "material": { "tension": 1, "density": 1, "damping": 0.4 },
  "integrator": { "method": "rkf45", "tolerance": 1e-5 },
  "pokes": [
    { "level": 6, "face": 2080, "barycentric": [0.25, 0.25, 0.5], "force_n": -1.5, "radius_m": 0.15, "onset_s": 0.5, "duration_s": 0.6 },
    { "level": 6, "face": 11000, "barycentric": [0.4, 0.3, 0.3], "force_n": -1.2, "radius_m": 0.12, "onset_s": 1.5, "duration_s": 0.6 }
  ],
  "peers": { "expected": 3, "roles": ["actor", "actor", "viewer"], "renderer": "viewer" },
  "network": { "coupling": "loose", "replication_hz": 30, "encoding": "quantised", "bits": 16 },
  "observe": true
};

/// What the create form lists. A session a browser creates has no geometry yet: the first
/// `membrane-peer join` makes a sphere scene's and uploads it (a mesh file's needs `host`).
export const bundledScenes = [
  { name: "observed-sphere", scene: observedSphere },
];
