// The editing page of `dirax view`: renders the exported GLSL ES 3.0 shader with WebGL2,
// one slider per parameter component, a time control for iTime, a live-compiled animate()
// function, and "Save parameters" (POST /params; the server checks and writes params.json).
// It sends the server nothing but parameter values. `window.diraxView` is for tests.
"use strict";

const view = {
  ready: false, frames: 0, error: null, compiles: 0, saved: null,
  doc: null, gl: null, program: null, locations: {}, values: {},
  time: 0, playing: false, before: "", after: "",
};
window.diraxView = view;

const $ = (id) => document.getElementById(id);

function fail(message) {
  view.error = message;
  $("errors").textContent = message;
  $("subtitle").textContent = "error";
}

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    const log = gl.getShaderInfoLog(shader) || "unknown compile error";
    gl.deleteShader(shader);
    throw new Error(log);
  }
  return shader;
}

// The line numbers of the GLSL log, told also as lines of the animate box.
function explain(log) {
  const first = view.before.split("\n").length; // the line where the box's text starts
  const count = $("animate").value.split("\n").length;
  return log.replace(/(ERROR|WARNING): (\d+):(\d+):/g, (whole, kind, file, line) => {
    const k = Number(line) - first + 1;
    return k >= 1 && k <= count ? `${kind}: line ${k} of the box:` : whole;
  });
}

function link(animateSource) {
  const gl = view.gl;
  const fragment = view.before + animateSource + view.after;
  const vs = compile(gl, gl.VERTEX_SHADER, view.doc.vertex);
  let fs;
  try {
    fs = compile(gl, gl.FRAGMENT_SHADER, fragment);
  } catch (error) {
    gl.deleteShader(vs);
    throw error;
  }
  const program = gl.createProgram();
  gl.attachShader(program, vs);
  gl.attachShader(program, fs);
  gl.bindAttribLocation(program, 0, "dx_corner");
  gl.linkProgram(program);
  gl.deleteShader(vs);
  gl.deleteShader(fs);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
    const log = gl.getProgramInfoLog(program) || "unknown link error";
    gl.deleteProgram(program);
    throw new Error(log);
  }
  const locations = {
    iResolution: gl.getUniformLocation(program, "iResolution"),
    iTime: gl.getUniformLocation(program, "iTime"),
  };
  for (const p of view.doc.params) {
    locations[p.name] = gl.getUniformLocation(program, p.uniform); // null if optimized out
  }
  return { program, locations };
}

// Compile the shader with this animate() text; keep the last good program on failure.
function recompile() {
  const text = $("animate").value;
  try {
    const made = link(text);
    if (view.program) view.gl.deleteProgram(view.program);
    view.program = made.program;
    view.locations = made.locations;
    view.compiles += 1;
    $("errors").textContent = "";
    $("compile-status").textContent = "compiled";
    $("compile-status").className = "ok";
    view.error = null;
    requestDraw();
    return true;
  } catch (error) {
    view.error = explain(String(error.message || error));
    $("errors").textContent = view.error;
    $("compile-status").textContent = "error (showing the last good shader)";
    $("compile-status").className = "";
    return false;
  }
}

function setUniform(gl, location, size, values) {
  if (location === null) return;
  const data = new Float32Array(values);
  if (size === 1) gl.uniform1f(location, data[0]);
  else if (size === 2) gl.uniform2fv(location, data);
  else if (size === 3) gl.uniform3fv(location, data);
  else if (size === 4) gl.uniform4fv(location, data);
  else gl.uniform1fv(location, data); // float name[size]
}

function draw() {
  const gl = view.gl;
  if (!view.program) return;
  const canvas = gl.canvas;
  gl.viewport(0, 0, canvas.width, canvas.height);
  gl.useProgram(view.program);
  gl.uniform3f(view.locations.iResolution, canvas.width, canvas.height, 1.0);
  gl.uniform1f(view.locations.iTime, view.time);
  for (const p of view.doc.params) {
    setUniform(gl, view.locations[p.name], p.size, view.values[p.name]);
  }
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  view.frames += 1;
}

let drawPending = false;
function requestDraw() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => {
    drawPending = false;
    draw();
  });
}

function format(v) {
  const a = Math.abs(v);
  return a !== 0 && (a >= 1e5 || a < 1e-3) ? v.toExponential(3) : String(Number(v.toFixed(4)));
}

function buildSliders() {
  const box = $("sliders");
  box.textContent = "";
  for (const p of view.doc.params) {
    const values = Array.isArray(p.value) ? p.value.slice() : [p.value];
    view.values[p.name] = values;
    for (let i = 0; i < p.size; i += 1) {
      const row = document.createElement("div");
      row.className = "row";
      const label = document.createElement("label");
      const id = `param-${p.uniform}-${i}`;
      label.htmlFor = id;
      label.textContent = p.vector ? `${p.name}[${i}]` : p.name;
      label.title = `${label.textContent}: range [${p.range[i][0]}, ${p.range[i][1]}]`;
      if (p.dirac.includes(i)) {
        const mark = document.createElement("span");
        mark.className = "dirac";
        mark.textContent = " δ";
        label.appendChild(mark);
      }
      const slider = document.createElement("input");
      slider.type = "range";
      slider.id = id;
      slider.min = String(p.range[i][0]);
      slider.max = String(p.range[i][1]);
      slider.step = "any";
      slider.value = String(values[i]);
      slider.dataset.param = p.name;
      slider.dataset.index = String(i);
      const shown = document.createElement("output");
      shown.htmlFor = id;
      shown.textContent = format(values[i]);
      slider.addEventListener("input", () => {
        view.values[p.name][i] = slider.valueAsNumber;
        shown.textContent = format(slider.valueAsNumber);
        requestDraw();
      });
      row.append(label, slider, shown);
      box.appendChild(row);
    }
  }
}

function tick(last) {
  if (!view.playing) return;
  requestAnimationFrame((now) => {
    const slider = $("time");
    const span = Number(slider.max);
    view.time = (view.time + Math.max(0, now - last) / 1000) % span;
    slider.value = String(view.time);
    $("time-value").textContent = `${view.time.toFixed(2)} s`;
    draw();
    tick(now);
  });
}

function setupTime() {
  const slider = $("time");
  const button = $("play");
  slider.addEventListener("input", () => {
    view.time = slider.valueAsNumber;
    $("time-value").textContent = `${view.time.toFixed(2)} s`;
    requestDraw();
  });
  button.addEventListener("click", () => {
    view.playing = !view.playing;
    button.textContent = view.playing ? "Pause" : "Play";
    if (view.playing) tick(performance.now());
  });
}

function setupAnimate() {
  const box = $("animate");
  box.value = view.doc.animate;
  let timer = null;
  box.addEventListener("input", () => {
    clearTimeout(timer);
    timer = setTimeout(recompile, 250);
  });
  box.addEventListener("keydown", (event) => {
    if (event.key === "Tab") { // indent instead of leaving the box
      event.preventDefault();
      box.setRangeText("    ", box.selectionStart, box.selectionEnd, "end");
    }
  });
}

async function save() {
  const status = $("save-status");
  const body = {};
  for (const p of view.doc.params) {
    body[p.name] = p.vector ? view.values[p.name].slice() : view.values[p.name][0];
  }
  status.textContent = "saving…";
  status.className = "";
  try {
    const response = await fetch("/params", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(body),
    });
    const answer = await response.json();
    view.saved = { status: response.status, answer };
    if (response.ok) {
      status.textContent = `saved ${answer.names.length} parameter(s) to ${answer.saved}`;
      status.className = "ok";
    } else {
      status.textContent = `not saved (HTTP ${response.status}): ${answer.error}`;
      status.className = "bad";
    }
  } catch (error) {
    view.saved = { status: 0, answer: { error: String(error) } };
    status.textContent = `not saved: ${error}`;
    status.className = "bad";
  }
}

async function main() {
  let doc;
  try {
    const response = await fetch("/shader");
    doc = await response.json();
    if (!response.ok) throw new Error(doc.error || `HTTP ${response.status}`);
  } catch (error) {
    fail(`cannot load the shader: ${error}`);
    return;
  }
  view.doc = doc;
  const at = doc.glsl.indexOf(doc.animate);
  if (at < 0) {
    fail("the shader has no animate() function to edit");
    return;
  }
  view.before = doc.glsl.slice(0, at);
  view.after = doc.glsl.slice(at + doc.animate.length);
  $("title").textContent = `dirax view: ${doc.name}`;
  const removed = doc.removed.length ? `, without ${doc.removed.join(", ")}` : "";
  $("subtitle").textContent =
    `${doc.width}x${doc.height}${removed}; from ${doc.source || "defaults"}; saves to ${doc.save_to}`;
  const canvas = $("view");
  canvas.width = doc.width;
  canvas.height = doc.height;
  const gl = canvas.getContext("webgl2", {
    alpha: false, antialias: false, depth: false, preserveDrawingBuffer: true,
  });
  if (!gl) {
    fail("this browser has no WebGL2");
    return;
  }
  view.gl = gl;
  const buffer = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
  gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(doc.corners), gl.STATIC_DRAW);
  gl.enableVertexAttribArray(0);
  gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
  buildSliders();
  setupTime();
  setupAnimate();
  $("save").addEventListener("click", save);
  if (!recompile()) {
    fail(`the exported shader does not compile here:\n${view.error}`);
    return;
  }
  view.ready = true;
}

main();
