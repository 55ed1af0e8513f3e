// A second, independent validator (ajv, JSON Schema 2020-12) checks shared/config.schema.json,
// the shipped configs, and that it and our C++ validator find the same violations in bad files.
// Run by CTest as config/ajv_schema; env ROVDEPTH_SOURCE_DIR and ROVDEPTH_SCHEMA_CHECK (the
// config_schema_check command) come from tests/config/CMakeLists.txt.

import { test } from "node:test";
import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { pathToFileURL } from "node:url";
import Ajv2020 from "ajv/dist/2020.js";

const sourceDir = process.env.ROVDEPTH_SOURCE_DIR;
const schemaCheck = process.env.ROVDEPTH_SCHEMA_CHECK;
const printParamsSchema = process.env.ROVDEPTH_PRINT_PARAMS_SCHEMA;
assert.ok(sourceDir && schemaCheck && printParamsSchema,
  "ROVDEPTH_SOURCE_DIR, ROVDEPTH_SCHEMA_CHECK and ROVDEPTH_PRINT_PARAMS_SCHEMA must be set");

const schemaFile = join(sourceDir, "shared", "config.schema.json");
const readJson = (file) => JSON.parse(readFileSync(file, "utf8"));
const schema = readJson(schemaFile);
const shippedConfig = readJson(join(sourceDir, "config", "synthetic-dive.json"));
const shippedArm = readJson(join(sourceDir, "config", "comas-arm.json"));

// strict: unknown keywords or misplaced ones are errors in ajv too, not warnings.
// discriminator: the OpenAPI keyword beside "oneOf" (source and joints), which ajv checks at
// compile time (a string const per branch, distinct, required) and uses to pick one branch.
const ajv = new Ajv2020({ discriminator: true, strict: true, allErrors: true, allowUnionTypes: true });
ajv.addSchema(schema);
const validateConfig = ajv.getSchema(schema.$id);
const validateArm = ajv.getSchema(`${schema.$id}#/$defs/arm_file`);

const escapeKey = (key) => key.replace(/~/g, "~0").replace(/\//g, "~1");

// ajv's errors as "path keyword", with the path of the key itself for required,
// additionalProperties and a discriminator's unknown tag (error "mapping"; a missing or
// non-string tag, error "tag", stays at the object), as our validator reports them.
function ajvViolations(validate, instance) {
  if (validate(instance)) return [];
  const out = new Set();
  for (const error of validate.errors) {
    let path = error.instancePath;
    if (error.keyword === "required") path += `/${escapeKey(error.params.missingProperty)}`;
    if (error.keyword === "additionalProperties") {
      path += `/${escapeKey(error.params.additionalProperty)}`;
    }
    if (error.keyword === "discriminator" && error.params.error === "mapping") {
      path += `/${escapeKey(error.params.tag)}`;
    }
    out.add(`${path} ${error.keyword}`);
  }
  return [...out].sort();
}

function ourViolations(pointer, instance, folder, name) {
  const file = join(folder, `${name}.json`);
  writeFileSync(file, JSON.stringify(instance, null, 2));
  const run = spawnSync(schemaCheck, [schemaFile, pointer, file], { encoding: "utf8" });
  assert.ok(run.status === 0 || run.status === 1, `config_schema_check failed: ${run.stderr}`);
  const violations = JSON.parse(run.stdout);
  assert.equal(run.status === 0, violations.length === 0);
  return [...new Set(violations.map((v) => `${v.path} ${v.keyword}`))].sort();
}

const clone = (value) => structuredClone(value);

test("ajv compiles the schema in strict mode", () => {
  assert.equal(typeof validateConfig, "function");
  assert.equal(typeof validateArm, "function");
});

test("ajv accepts the shipped configs", () => {
  assert.deepEqual(ajvViolations(validateConfig, shippedConfig), []);
  assert.deepEqual(ajvViolations(validateArm, shippedArm), []);
  const inline = clone(shippedConfig);
  inline.arm = clone(shippedArm);
  assert.deepEqual(ajvViolations(validateConfig, inline), []);
});

// Encoders of the five joints, the fewest keys and every key.
const canopenJoints = () => [
  { node_id: 1 },
  { node_id: 2, cob_id: 0x182, byte_offset: 0, width_bytes: 4, byte_order: "little", signed: false,
    counts_per_revolution: 262144, revolutions: 4096, zero_offset_counts: -2147483648, direction: -1,
    gear_ratio: 1.5, read_resolution_by_sdo: false },
  { node_id: 3, width_bytes: 2, byte_order: "big", signed: true, zero_offset_counts: 4294967295 },
  { node_id: 4, counts_per_revolution: 2147483648, revolutions: 65536 },
  { node_id: 127, cob_id: 2047, byte_offset: 7, width_bytes: 1 },
];
// A valid joints section of each type but the shipped one.
const jointsOfEachType = {
  canopen: () => ({ type: "canopen", interface: "can0", joints: canopenJoints() }),
  canopenEveryKey: () => ({
    type: "canopen", interface: "fd:3", nmt_start: true, heartbeat_timeout_ms: 0,
    position_timeout_ms: 50, sdo_timeout_ms: 10000, joints: canopenJoints(),
  }),
  candump: () => ({
    type: "candump", file: "dive.log", speed: 100, loop: false, heartbeat_timeout_ms: 60000,
    position_timeout_ms: 60000, joints: canopenJoints(),
  }),
  fixed: () => ({ type: "fixed", q_deg: [0, 10, -20, 30, 360], rate_hz: 1000 }),
};

test("ajv accepts a joints section of each type", () => {
  for (const [name, joints] of Object.entries(jointsOfEachType)) {
    const config = clone(shippedConfig);
    config.joints = joints();
    assert.deepEqual(ajvViolations(validateConfig, config), [], name);
  }
});

// A camera in the photogrammetric model (README, Camera models).
const photogrammetricCamera = () => ({
  model: "photogrammetric", principal_distance_px: 700, x0_px: 641.2, y0_px: 481.7,
  k1: 0.24, k2: 0.36, k3: -0.17, p1: 0.0012, p2: -0.0016, b1: 0.004, b2: -0.002,
});

test("ajv accepts cameras in either model, the OpenCV one with or without its tag", () => {
  const config = clone(shippedConfig);
  config.rig.left = photogrammetricCamera();
  config.rig.right.model = "opencv";
  assert.deepEqual(ajvViolations(validateConfig, config), []);
});

// Each case: [name, schema pointer, function making the bad document].
const badConfigs = [
  ["unknown key", (c) => { c.matcher.sgbm.blok_size = 7; }],
  ["wrong type", (c) => { c.source.fps = "ten"; }],
  ["not an integer", (c) => { c.joints.encoder_bits = 13.5; }],
  ["above maximum", (c) => { c.matcher.elas.beta = 20; }],
  ["at exclusive minimum", (c) => { c.rig.left.fx_px = 0; }],
  ["negative alpha", (c) => { c.overlay.alpha = -0.2; }],
  ["missing required", (c) => { delete c.rig.left.fx_px; delete c.name; }],
  ["bad enum", (c) => { c.matcher.type = "bm"; c.matcher.elas.preset = "fast"; }],
  ["short rotation", (c) => { c.housing_from_camera.rotation.pop(); }],
  ["long translation", (c) => { c.rig.right_from_left.translation_mm.push(1); }],
  ["rotation entry of wrong type", (c) => { c.housing_from_camera.rotation[1][2] = "0"; }],
  ["empty name", (c) => { c.name = ""; }],
  ["arm neither string nor object", (c) => { c.arm = 42; }],
  ["empty arm path", (c) => { c.arm = ""; }],
  ["inline arm missing parts", (c) => { c.arm = clone(shippedArm); delete c.arm.dh; c.arm.x = 1; }],
  ["port out of range", (c) => { c.server.port = 70000; c.server.bind = ""; }],
  ["section of wrong type", (c) => { c.staleness = [1000, 200]; }],
  ["many at once", (c) => {
    c.source.seed = -1; c.source.haze = 2; c.joints.type = "can"; c.rig.image_width_px = 8.5;
    c.matcher.elas.ipol_gap_width = 100001; c.nearest_surface.closest_pixels = 0; c.extra = {};
  }],
  ["document not an object", () => [1, 2, 3]],
  // The discriminated unions (source, joints): the tag picks the one branch that applies.
  ["unknown source type", (c) => { c.source.type = "camera"; c.source.fps = -1; }],
  ["unknown joints type", (c) => { c.joints.type = "CANopen"; }],
  ["missing joints type", (c) => { delete c.joints.type; }],
  ["joints type not a string", (c) => { c.joints.type = 5; }],
  ["joints not an object", (c) => { c.joints = "simulated"; }],
  ["a field of another branch", (c) => { c.joints.interface = "can0"; c.source.file = "x.log"; }],
  ["a simulated field in fixed", (c) => { c.joints = { type: "fixed", q_deg: [0, 0, 0, 0, 0], period_s: 3 }; }],
  ["bad values inside canopen", (c) => {
    c.joints = jointsOfEachType.canopenEveryKey();
    c.joints.nmt_start = "yes"; c.joints.sdo_timeout_ms = 0; c.joints.heartbeat_timeout_ms = -1;
    c.joints.joints[0].node_id = 128; c.joints.joints[1].cob_id = 2048;
    c.joints.joints[2].direction = 0; c.joints.joints[3].byte_order = "middle";
    c.joints.joints[4].counts_per_revolution = 0; c.joints.joints[4].gear = 2;
  }],
  ["canopen without interface or joints", (c) => { c.joints = { type: "canopen" }; }],
  ["canopen with four joints", (c) => { c.joints = jointsOfEachType.canopen(); c.joints.joints.pop(); }],
  ["canopen joint without node_id", (c) => { c.joints = jointsOfEachType.canopen(); delete c.joints.joints[2].node_id; }],
  ["candump bad values", (c) => {
    c.joints = jointsOfEachType.candump(); c.joints.file = ""; c.joints.speed = 0; c.joints.loop = 1;
  }],
  ["fixed without q_deg, too fast", (c) => { c.joints = { type: "fixed", rate_hz: 1001 }; }],
  // The cameras' models (if / then / else on "model", which may be omitted for OpenCV's).
  ["photogrammetric bad values", (c) => {
    c.rig.left = photogrammetricCamera(); c.rig.left.b2 = 0.5; c.rig.left.principal_distance_px = 0;
  }],
  ["photogrammetric with an OpenCV field, missing b1", (c) => {
    c.rig.right = photogrammetricCamera(); delete c.rig.right.b1; c.rig.right.fx_px = 700;
  }],
  ["unknown camera model", (c) => { c.rig.left.model = "fisheye"; }],
  ["camera model not a string", (c) => { c.rig.left.model = 5; }],
  ["OpenCV camera with a photogrammetric field", (c) => { c.rig.left.b1 = 0.01; }],
  ["camera not an object", (c) => { c.rig.right = [700, 700]; }],
].map(([name, edit]) => [name, "", edit, shippedConfig]);

const badArms = [
  ["three dh rows", (a) => { a.dh.pop(); }],
  ["four-bar unknown key", (a) => { a.four_bar.length_mm = 3; }],
  ["limit of wrong type", (a) => { a.joint_limits[1].max_deg = "80"; }],
  ["dh row missing alpha", (a) => { delete a.dh[3].alpha_deg; }],
  ["angle out of range", (a) => { a.dh[0].alpha_deg = 400; a.four_bar.delta_deg = -91; }],
  ["arm is a string", () => "comas-arm.json"],
].map(([name, edit]) => [name, "/$defs/arm_file", edit, shippedArm]);

test("ajv and our validator find the same violations in bad files", () => {
  const folder = mkdtempSync(join(tmpdir(), "rovdepth-ajv-"));
  try {
    const validators = { "": validateConfig, "/$defs/arm_file": validateArm };
    [...badConfigs, ...badArms].forEach(([name, pointer, edit, base], index) => {
      const document = clone(base);
      const replaced = edit(document);
      const instance = replaced === undefined ? document : replaced;
      const expected = ajvViolations(validators[pointer], instance);
      assert.notDeepEqual(expected, [], `${name}: ajv found nothing wrong`);
      assert.deepEqual(ourViolations(pointer, instance, folder, `case${index}`), expected, name);
    });
    assert.deepEqual(ourViolations("", shippedConfig, folder, "shipped"), []);
    const photogrammetric = clone(shippedConfig);
    photogrammetric.rig.left = photogrammetricCamera();
    photogrammetric.rig.right.model = "opencv";
    assert.deepEqual(ourViolations("", photogrammetric, folder, "photogrammetric"), []);
    for (const [name, joints] of Object.entries(jointsOfEachType)) {
      const config = clone(shippedConfig);
      config.joints = joints();
      assert.deepEqual(ourViolations("", config, folder, `joints-${name}`), [], name);
    }
    assert.deepEqual(ourViolations("/$defs/arm_file", shippedArm, folder, "shipped-arm"), []);
  } finally {
    rmSync(folder, { recursive: true, force: true });
  }
});

// The generated REST schema (GET /api/v1/params/schema) is a strict 2020-12 schema once its two
// annotation keywords are declared, and the params document (the config, arm inline) passes it.
// Its unions are written out as the branch the document's tags select (no discriminator: the
// ajv below has not even the option).
test("ajv compiles the REST params schema and accepts the params document", () => {
  const run = spawnSync(printParamsSchema, [join(sourceDir, "config", "synthetic-dive.json")],
                        { encoding: "utf8" });
  assert.equal(run.status, 0, run.stderr);
  const paramsSchema = JSON.parse(run.stdout);
  const strictAjv = new Ajv2020({
    allErrors: true, strict: true, allowUnionTypes: true, keywords: ["x-effect", "x-unit"],
  });
  const validateParams = strictAjv.compile(paramsSchema);
  const inline = clone(shippedConfig);
  inline.arm = clone(shippedArm);
  assert.ok(validateParams(inline), JSON.stringify(validateParams.errors));
  const tooBright = clone(inline);
  tooBright.overlay.alpha = 1.5;
  assert.equal(validateParams(tooBright), false);
  assert.equal(paramsSchema.properties.overlay.properties.alpha["x-effect"], "live");
  assert.equal(paramsSchema.properties.arm.readOnly, true);
  const { source, joints } = paramsSchema.properties;
  assert.equal(source.properties.fps["x-effect"], "live");
  assert.equal(source.properties.type.const, "synthetic");
  assert.equal(source.additionalProperties, false);
  assert.equal(joints.readOnly, true);
  assert.equal(joints.properties.type.const, "simulated");
  assert.ok(!("oneOf" in source) && !("oneOf" in joints) && !("discriminator" in joints));
  const otherJoints = clone(inline);
  otherJoints.joints = jointsOfEachType.fixed();
  assert.equal(validateParams(otherJoints), false, "the params schema is the simulated branch's");
});

// The browser's widget generator (web/lib/widgets.js) reads the written-out branches as it read
// the plain objects before: the synthetic source's parameters get their widgets.
test("the browser's widgets come from the REST params schema", async () => {
  const { widgetsFromSchema, Kind } = await import(
    pathToFileURL(join(sourceDir, "web", "lib", "widgets.js")).href);
  const run = spawnSync(printParamsSchema, [join(sourceDir, "config", "synthetic-dive.json")],
                        { encoding: "utf8" });
  assert.equal(run.status, 0, run.stderr);
  const result = widgetsFromSchema(JSON.parse(run.stdout));
  assert.ok(result.ok, result.error);
  assert.deepEqual(result.problems, []);
  const byPointer = new Map(result.widgets.map((widget) => [widget.pointer, widget]));
  assert.equal(byPointer.get("/source/fps").kind, Kind.SLIDER);
  assert.equal(byPointer.get("/source/marine_snow").kind, Kind.TOGGLE);
  assert.equal(byPointer.get("/source/type").kind, Kind.READ_ONLY);
  assert.equal(byPointer.get("/joints").kind, Kind.READ_ONLY);
});
