// The metrics page: load the wasm package, score a dropped or picked glTF file, show a table.
const $ = (id) => document.getElementById(id);

// What each field of the metrics object means, in display order.
const FIELDS = [
  ["islands", "UV islands"],
  ["pack", "packing efficiency: UV area / bounding-box area (higher is better)"],
  ["e_conf", "conformal distortion, area-weighted (ideal 1)"],
  ["e_iso", "isometric distortion, area-weighted (ideal 1)"],
  ["overlap", "overlapping UV area fraction (ideal 0)"],
  ["flipped", "fraction of faces flipped against their island (ideal 0)"],
  ["s_rect", "boundary straightness S_rect (0 = straight)"],
];

function showError(message) {
  $("error").textContent = message;
  $("result").hidden = true;
}

function showMetrics(m) {
  const body = $("result").querySelector("tbody");
  body.replaceChildren();
  const known = new Set(FIELDS.map(([k]) => k));
  const rows = [...FIELDS, ...Object.keys(m).filter((k) => !known.has(k)).map((k) => [k, ""])];
  for (const [key, meaning] of rows) {
    if (!(key in m)) continue;
    const v = m[key];
    const tr = document.createElement("tr");
    const cells = [key, Number.isInteger(v) ? String(v) : Number(v).toFixed(4), meaning];
    cells.forEach((text, i) => {
      const td = document.createElement("td");
      td.textContent = text;
      if (i === 1) td.className = "num";
      tr.append(td);
    });
    body.append(tr);
  }
  $("result").hidden = false;
}

async function main() {
  let dreamuv;
  try {
    dreamuv = await import("./pkg/dreamuv.js");
    await dreamuv.default();
  } catch (e) {
    showError(`The wasm package did not load (${e.message}). Build it with ./build.sh, then reload.`);
    return;
  }
  $("version").textContent = `dreamuv ${dreamuv.version()}`;

  async function score(file) {
    $("error").textContent = "";
    $("status").textContent = `${file.name}: scoring...`;
    try {
      const bytes = new Uint8Array(await file.arrayBuffer());
      const t0 = performance.now();
      const m = dreamuv.metrics(bytes);
      const ms = performance.now() - t0;
      $("status").textContent = `${file.name}: ${(bytes.length / 1024).toFixed(1)} KiB, scored in ${ms.toFixed(1)} ms`;
      showMetrics(m);
    } catch (e) {
      $("status").textContent = "";
      showError(`${file.name}: ${e.message}`);
    }
  }

  const drop = $("drop");
  $("file").addEventListener("change", (e) => e.target.files[0] && score(e.target.files[0]));
  drop.addEventListener("dragover", (e) => {
    e.preventDefault();
    drop.classList.add("over");
  });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("over");
    const file = e.dataTransfer.files[0];
    if (file) score(file);
  });
}

main();
