// SPDX-License-Identifier: Apache-2.0
// Bundles the page: node build.mjs SRC_DIR OUT_DIR NODE_MODULES. One script and one style sheet
// (uPlot's included), the HTML copied; nothing is loaded from anywhere else at run time.
import { copyFileSync, mkdirSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { join, resolve } from "node:path";

const [src, out, nodeModules] = process.argv.slice(2);
if (!src || !out || !nodeModules) {
  console.error("usage: node build.mjs SRC_DIR OUT_DIR NODE_MODULES");
  process.exit(2);
}
// The packages are installed in the build tree, not beside this script.
const { build } = createRequire(join(resolve(nodeModules), "resolver.js"))("esbuild");
rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
await build({
  entryPoints: [join(src, "app.js")],
  bundle: true,
  minify: true,
  sourcemap: true,
  format: "esm",
  target: "es2020",
  outdir: out,
  nodePaths: [nodeModules],
  logLevel: "warning",
});
copyFileSync(join(src, "index.html"), join(out, "index.html"));
