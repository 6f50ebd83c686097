// A small WebGL2 viewer: the mesh with a checker texture mapped by a chosen UV set, orbit (drag) and zoom
// (wheel), and one highlighted set of faces (the island under the pointer in the layout view). Geometry is
// drawn unindexed, one vertex per face corner, so UVs split at seams as they should.

const VS = `#version 300 es
in vec3 a_pos; in vec3 a_nrm; in vec2 a_uv; in float a_hl;
uniform mat4 u_mvp; uniform mat4 u_model;
out vec3 v_nrm; out vec2 v_uv; out float v_hl;
void main() {
  v_nrm = mat3(u_model) * a_nrm;
  v_uv = a_uv;
  v_hl = a_hl;
  gl_Position = u_mvp * vec4(a_pos, 1.0);
}`;

const FS = `#version 300 es
precision highp float;
in vec3 v_nrm; in vec2 v_uv; in float v_hl;
uniform sampler2D u_tex; uniform bool u_textured; uniform bool u_highlight;
out vec4 color;
void main() {
  vec3 n = normalize(v_nrm);
  if (!gl_FrontFacing) n = -n;
  float light = 0.35 + 0.65 * max(dot(n, normalize(vec3(0.4, 0.8, 0.6))), 0.0);
  bool bad = any(isnan(v_uv)) || any(isinf(v_uv));
  vec3 base = (u_textured && !bad) ? texture(u_tex, v_uv).rgb : vec3(0.75);
  if (u_highlight) base = v_hl > 0.5 ? mix(base, vec3(1.0, 0.55, 0.1), 0.45) : base * 0.3 + 0.45;
  color = vec4(base * light, 1.0);
}`;

function compile(gl, type, src) {
  const s = gl.createShader(type);
  gl.shaderSource(s, src);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
  return s;
}

/** A 512² checker: 8x8 big cells in two tones, each split 2x2, with u/v tinting so orientation shows. */
function checkerPixels(size = 512) {
  const px = new Uint8Array(size * size * 4);
  for (let y = 0; y < size; y++) {
    for (let x = 0; x < size; x++) {
      const cx = Math.floor((x * 8) / size), cy = Math.floor((y * 8) / size);
      const fx = Math.floor((x * 16) / size), fy = Math.floor((y * 16) / size);
      const big = (cx + cy) % 2 === 0;
      const small = (fx + fy) % 2 === 0;
      const v = big ? (small ? 235 : 205) : small ? 70 : 95;
      const i = (y * size + x) * 4;
      px[i] = Math.min(255, v + (x / size) * 40);
      px[i + 1] = v;
      px[i + 2] = Math.min(255, v + (y / size) * 40);
      px[i + 3] = 255;
    }
  }
  return px;
}

function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0];
}

function mul(a, b) {
  const o = new Array(16).fill(0);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) o[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
  return o;
}

function lookAt(eye, target, up) {
  const sub = (a, b) => a.map((x, i) => x - b[i]);
  const norm = (a) => { const l = Math.hypot(...a) || 1; return a.map((x) => x / l); };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const z = norm(sub(eye, target)), x = norm(cross(up, z)), y = cross(z, x);
  return [x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0, -dot(x, eye), -dot(y, eye), -dot(z, eye), 1];
}

export class MeshView {
  /** Throws when the browser has no WebGL2 (the page shows the message). */
  constructor(canvas) {
    const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2, so the 3D view is off");
    this.gl = gl;
    this.canvas = canvas;
    const prog = gl.createProgram();
    gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, VS));
    gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(`shader link: ${gl.getProgramInfoLog(prog)}`);
    this.prog = prog;
    this.loc = {
      mvp: gl.getUniformLocation(prog, "u_mvp"),
      model: gl.getUniformLocation(prog, "u_model"),
      textured: gl.getUniformLocation(prog, "u_textured"),
      highlight: gl.getUniformLocation(prog, "u_highlight"),
    };
    this.vao = gl.createVertexArray();
    this.buffers = {};
    for (const [name, size] of [["a_pos", 3], ["a_nrm", 3], ["a_uv", 2], ["a_hl", 1]]) {
      const b = gl.createBuffer();
      this.buffers[name] = b;
      gl.bindVertexArray(this.vao);
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      const loc = gl.getAttribLocation(prog, name);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
    }
    const tex = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, 512, 512, 0, gl.RGBA, gl.UNSIGNED_BYTE, checkerPixels(512));
    gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
    this.count = 0;
    this.textured = false;
    this.yaw = 0.7;
    this.pitch = 0.35;
    this.dist = 3;
    this.center = [0, 0, 0];
    this.radius = 1;
    this.#controls();
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  /** New geometry: `mesh` from `meshData()` (positions, indices, per-corner normals). */
  setMesh(mesh) {
    const gl = this.gl;
    const n = mesh.indices.length;
    const pos = new Float32Array(n * 3);
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let c = 0; c < n; c++) {
      const v = mesh.indices[c];
      for (let k = 0; k < 3; k++) {
        const x = mesh.positions[v * 3 + k];
        pos[c * 3 + k] = x;
        lo[k] = Math.min(lo[k], x);
        hi[k] = Math.max(hi[k], x);
      }
    }
    this.center = lo.map((x, k) => (x + hi[k]) / 2);
    this.radius = Math.max(1e-6, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
    this.dist = this.radius * 2.6;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers.a_pos);
    gl.bufferData(gl.ARRAY_BUFFER, pos, gl.STATIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers.a_nrm);
    gl.bufferData(gl.ARRAY_BUFFER, mesh.normals, gl.STATIC_DRAW);
    this.count = n;
    this.setHighlight(null);
    this.setUv(null);
  }

  /** Faces to highlight (a per-face 0/1 array, e.g. one UV island), or null for none. */
  setHighlight(faces) {
    const gl = this.gl;
    this.highlighted = !!faces;
    const data = new Float32Array(this.count);
    if (faces) for (let c = 0; c < this.count; c++) data[c] = faces[Math.floor(c / 3)] ? 1 : 0;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers.a_hl);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    this.draw();
  }

  /** Nothing to show. */
  clear() {
    this.count = 0;
    this.draw();
  }

  /** UVs per face corner (6 floats per face, v up), or null for an untextured grey mesh. */
  setUv(uv) {
    const gl = this.gl;
    this.textured = !!uv;
    const data = uv ? new Float32Array(uv.length) : new Float32Array(this.count * 2);
    if (uv) {
      // v up in the crate; textures are sampled with t down from the top row, as glTF does.
      for (let i = 0; i < uv.length; i += 2) {
        data[i] = uv[i];
        data[i + 1] = 1 - uv[i + 1];
      }
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers.a_uv);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    this.draw();
  }

  draw() {
    const gl = this.gl, c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(c.clientWidth * dpr)), h = Math.max(1, Math.round(c.clientHeight * dpr));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.96, 0.96, 0.97, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    if (!this.count) return;
    gl.enable(gl.DEPTH_TEST);
    const eye = [
      this.center[0] + this.dist * Math.cos(this.pitch) * Math.sin(this.yaw),
      this.center[1] + this.dist * Math.sin(this.pitch),
      this.center[2] + this.dist * Math.cos(this.pitch) * Math.cos(this.yaw),
    ];
    const view = lookAt(eye, this.center, [0, 1, 0]);
    const proj = perspective(0.8, w / h, this.radius * 0.01, this.dist + this.radius * 4);
    gl.useProgram(this.prog);
    gl.uniformMatrix4fv(this.loc.mvp, false, mul(proj, view));
    gl.uniformMatrix4fv(this.loc.model, false, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    gl.uniform1i(this.loc.textured, this.textured ? 1 : 0);
    gl.uniform1i(this.loc.highlight, this.highlighted ? 1 : 0);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, this.count);
  }

  #controls() {
    const c = this.canvas;
    let drag = null;
    c.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointerup", () => { drag = null; });
    c.addEventListener("pointermove", (e) => {
      if (!drag) return;
      this.yaw -= (e.clientX - drag.x) * 0.01;
      this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + (e.clientY - drag.y) * 0.01));
      drag = { x: e.clientX, y: e.clientY };
      this.draw();
    });
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.dist = Math.max(this.radius * 0.3, Math.min(this.radius * 20, this.dist * Math.exp(e.deltaY * 0.001)));
      this.draw();
    }, { passive: false });
  }
}
