// The shipped model's weights for the page's workers, kept with the Cache API so a visit fetches them once.

/** The weights beside the engine (`pkg/default.safetensors`), or null when the page has none. */
export async function fetchWeights() {
  const url = new URL("./pkg/default.safetensors", import.meta.url);
  try {
    const cache = "caches" in self ? await caches.open("dreamuv-weights") : null;
    let res = cache ? await cache.match(url) : undefined;
    if (!res) {
      res = await fetch(url);
      if (!res.ok) return null;
      if (cache) await cache.put(url, res.clone());
    }
    return new Uint8Array(await res.arrayBuffer());
  } catch {
    return null;
  }
}
