// The independent runner the detector tests compare against: an unmodified .tflite file run by
// @tensorflow/tfjs-tflite (Google's TFLite C++ runtime with the XNNPACK delegate, compiled to
// WebAssembly), one thread, under plain node. It is not our code path in any way, so it can judge
// ours. tools/setup_tflite_runner.sh installs the packages; tests/py/tflite_runner.py drives it.
//
//   node run_tflite.js MODEL.tflite INPUTS.f32 COUNT OUT_DIR
//
// INPUTS.f32: COUNT input tensors back to back, raw little-endian float32 in the model's input
// shape (NHWC, batch 1). The model is loaded once and run on each; OUT_DIR/<output name>.f32
// receives the COUNT results of that output back to back. COUNT 0 only loads the model and
// reports its signature. The last stdout line is JSON:
//   {"inputs": [[name, shape]], "outputs": [[name, shape]], "load_ms": x, "ms": [per run],
//    "cpu_ms": [per run]}
// ms is wall time of predict + reading the outputs back; cpu_ms the process's CPU time over the
// same span (one thread, so on a busy machine it is the better measure of the work itself).
// Any failure: a message on stderr and exit status 1.
'use strict';
const fs = require('fs');
const path = require('path');
const url = require('url');
const vm = require('vm');

// --- Make the package's browser loader work in node -------------------------------------------
// tfjs-tflite's loader believes it runs in a web worker when `window` is undefined: it then
// calls self.importScripts(<url of the emscripten JS>) and self.<name>_ModuleFactory(...), and
// builds that URL from self.location. Emscripten would then fetch() the .wasm, which node cannot
// do for file: URLs, so the binary is handed to the factory directly. The loader picks the
// multi-threaded build when MessageChannel + SharedArrayBuffer work; that build needs real
// workers, so MessageChannel is hidden and the single-threaded SIMD build is chosen.
const tfliteDir = path.dirname(require.resolve('@tensorflow/tfjs-tflite/package.json'));
const wasmDir = path.join(tfliteDir, 'wasm');
globalThis.self = globalThis;
globalThis.location = {origin: 'file://', href: url.pathToFileURL(wasmDir + '/').href,
                       protocol: 'file:'};
delete globalThis.MessageChannel;
globalThis.importScripts = (scriptUrl) => {
  const file = scriptUrl.startsWith('file:') ? url.fileURLToPath(scriptUrl) : scriptUrl;
  if (path.dirname(file) !== wasmDir || /threaded/.test(path.basename(file)))
    throw new Error(`unexpected loader script ${scriptUrl} (expected a non-threaded build in ${wasmDir})`);
  vm.runInThisContext(fs.readFileSync(file, 'utf8'), {filename: file});
  const wasmFile = file.replace(/\.js$/, '.wasm');
  for (const key of Object.keys(globalThis).filter(k => k.endsWith('_ModuleFactory'))) {
    const factory = globalThis[key];
    if (factory.haptic_wrapped) continue;
    globalThis[key] = (opts) => factory(Object.assign({}, opts, {wasmBinary: fs.readFileSync(wasmFile)}));
    globalThis[key].haptic_wrapped = true;
  }
};

const tf = require('@tensorflow/tfjs-core');
require('@tensorflow/tfjs-backend-cpu');
const tflite = require('@tensorflow/tfjs-tflite');

function fail(msg) {
  console.error('run_tflite.js: ' + msg);
  process.exit(1);
}

const numel = (shape) => shape.reduce((a, b) => a * b, 1);

async function main() {
  const args = process.argv.slice(2);
  if (args.length !== 4) fail('usage: node run_tflite.js MODEL.tflite INPUTS.f32 COUNT OUT_DIR');
  const [modelPath, inputsPath, countArg, outDir] = args;
  const count = Number(countArg);
  if (!Number.isInteger(count) || count < 0) fail(`COUNT must be a whole number >= 0, got '${countArg}'`);
  if (!fs.existsSync(modelPath)) fail(`${modelPath}: no such model file`);

  await tf.setBackend('cpu');
  tflite.setWasmPath(wasmDir + '/');
  const bytes = fs.readFileSync(modelPath);
  const t0 = process.hrtime.bigint();
  const model = await tflite.loadTFLiteModel(
      bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), {numThreads: 1});
  const loadMs = Number(process.hrtime.bigint() - t0) / 1e6;
  const inputs = model.inputs.map(t => [t.name, t.shape]);
  const outputs = model.outputs.map(t => [t.name, t.shape]);
  if (inputs.length !== 1) fail(`${modelPath}: ${inputs.length} inputs; this runner handles one`);
  for (const [name, shape] of inputs.concat(outputs))
    if (shape.some(d => !(d > 0))) fail(`${modelPath}: tensor ${name} has a dynamic shape [${shape}]`);
  for (const t of model.inputs.concat(model.outputs))
    if (t.dtype !== 'float32') fail(`${modelPath}: tensor ${t.name} is ${t.dtype}, expected float32`);

  const inShape = inputs[0][1];
  const inNumel = numel(inShape);
  const ms = [], cpuMs = [];
  if (count > 0) {
    const raw = fs.readFileSync(inputsPath);
    if (raw.byteLength !== count * inNumel * 4)
      fail(`${inputsPath}: ${raw.byteLength} bytes, expected ${count} x [${inShape}] float32 = ` +
           `${count * inNumel * 4} bytes`);
    const all = new Float32Array(raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.byteLength));
    fs.mkdirSync(outDir, {recursive: true});
    const sinks = outputs.map(([name]) => fs.openSync(path.join(outDir, name + '.f32'), 'w'));
    for (let i = 0; i < count; i++) {
      const x = tf.tensor(all.subarray(i * inNumel, (i + 1) * inNumel), inShape, 'float32');
      const ta = process.hrtime.bigint();
      const ca = process.cpuUsage();
      const y = model.predict(x);
      // A single-output model returns the tensor itself, a multi-output one a name -> tensor map.
      const data = outputs.map(([name]) => (y instanceof tf.Tensor ? y : y[name]).dataSync());
      ms.push(Number(process.hrtime.bigint() - ta) / 1e6);
      const cu = process.cpuUsage(ca);
      cpuMs.push((cu.user + cu.system) / 1e3);
      data.forEach((d, k) => {
        if (d.length !== numel(outputs[k][1]))
          fail(`output ${outputs[k][0]}: ${d.length} values, expected [${outputs[k][1]}]`);
        fs.writeSync(sinks[k], Buffer.from(d.buffer, d.byteOffset, d.byteLength));
      });
      tf.dispose([x, y]);
    }
    sinks.forEach(fd => fs.closeSync(fd));
  }
  console.log(JSON.stringify({inputs, outputs, load_ms: loadMs, ms, cpu_ms: cpuMs}));
}

main().catch(e => fail(e && e.stack || String(e)));
