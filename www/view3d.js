// The 3D view: the mesh with a checker texture mapped by a chosen UV set and that set's seams drawn on it,
// orbit (drag) and zoom (wheel), and one highlighted set of faces (the island under the pointer in the
// layout view). Drawing is done by
// the viewer module (crate/viewer, wgpu: WebGPU where the browser has an adapter, WebGL2 where not);
// this file only wires the canvas's events to it.

import initViewer, { Viewer } from "./pkg/dreamuv_viewer.js";

export class MeshView {
  /** The animation frame a change is drawn at (0: none pending). */
  #frame = 0;

  /** Resolves to a view on `canvas`; rejects with the reason when the browser can draw neither way. */
  static async create(canvas) {
    await initViewer();
    return new MeshView(canvas, await Viewer.create(canvas));
  }

  constructor(canvas, viewer) {
    this.canvas = canvas;
    this.viewer = viewer;
    /** "WebGPU" or "WebGL2". */
    this.backend = viewer.backend;
    /** Called with an Error when drawing fails (the page shows it); the view keeps its last state. */
    this.onerror = (e) => console.error(e);
    this.#controls();
    new ResizeObserver(() => this.draw()).observe(canvas);
    this.draw();
  }

  /** New geometry: `mesh` from `meshData()` (positions, indices, per-corner normals). */
  setMesh(mesh) {
    this.#guard(() => this.viewer.setMesh(mesh.positions, mesh.indices, mesh.normals));
    this.#redraw();
  }

  /** Faces to highlight (a per-face 0/1 array, e.g. one UV island), or null for none. Arrays, typed or not,
   * are copied into the viewer as they are. */
  setHighlight(faces) {
    this.#guard(() => this.viewer.setHighlight(faces));
    this.#redraw();
  }

  /** Nothing to show. */
  clear() {
    this.#guard(() => this.viewer.clear());
    this.#redraw();
  }

  /** UVs per face corner (6 floats per face, v up), or null for an untextured grey mesh; their seams are
   * drawn while `setShowSeams(true)` (the default). */
  setUv(uv) {
    this.#guard(() => this.viewer.setUv(uv));
    this.#redraw();
  }

  /** Draw the seams of the current UVs as lines on the mesh, or not. */
  setShowSeams(on) {
    this.viewer.showSeams = !!on;
    this.#redraw();
  }

  /** Seam segments of the current UVs (edges whose faces do not meet in UV), drawn or not. */
  get seamCount() {
    return this.viewer.seamCount;
  }

  /** Draw the change at the next animation frame, so the changes of one task (a new mesh and its UVs, the
   * UVs and the highlight) draw once, after the task, instead of once each inside it. */
  #redraw() {
    this.#frame ||= requestAnimationFrame(() => {
      this.#frame = 0;
      this.draw();
    });
  }

  /** Draw now (what pointer and wheel events do, and a pending change with them). */
  draw() {
    if (this.#frame) {
      cancelAnimationFrame(this.#frame);
      this.#frame = 0;
    }
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(c.clientWidth * dpr)), h = Math.max(1, Math.round(c.clientHeight * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    this.#guard(() => this.viewer.draw(w, h));
  }

  #guard(f) {
    try {
      f();
    } catch (e) {
      this.onerror(e instanceof Error ? e : new Error(String(e)));
    }
  }

  #controls() {
    const c = this.canvas;
    let drag = null;
    c.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointerup", () => { drag = null; });
    c.addEventListener("pointermove", (e) => {
      if (!drag) return;
      this.viewer.rotate(e.clientX - drag.x, e.clientY - drag.y);
      drag = { x: e.clientX, y: e.clientY };
      this.draw();
    });
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.viewer.zoom(e.deltaY);
      this.draw();
    }, { passive: false });
  }
}
