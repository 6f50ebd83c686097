// three.js: a BufferGeometry in, a new one out with `uv` and every other attribute carried through the split.
import { TorusKnotGeometry } from "three";
import { unwrapGeometry } from "dreamuv/three";

const source = new TorusKnotGeometry(1, 0.3, 64, 8);
source.deleteAttribute("uv");
const { geometry, result } = await unwrapGeometry(source, { method: "lscm+rectify" });
console.log(`${geometry.getAttribute("position").count} vertices, uv ${geometry.getAttribute("uv").count}, normal ${geometry.getAttribute("normal").count}, pack ${result.metrics.pack.toFixed(3)}`);
if (result.metrics.flipped !== 0 || geometry.getAttribute("uv").count !== geometry.getAttribute("normal").count) process.exit(1);
