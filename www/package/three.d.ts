import type { BufferGeometry } from "three";
import type { ArraysResult, UnwrapOptions } from "./index.js";

export function unwrapGeometry(
  geometry: BufferGeometry,
  options?: UnwrapOptions & { attribute?: string },
): Promise<{ geometry: BufferGeometry; result: ArraysResult }>;
