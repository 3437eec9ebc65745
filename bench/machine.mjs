// What machine a benchmark run is on, for BENCHMARKS.md: `node bench/machine.mjs OUT.json`.
// The clock is half the kernel's BogoMIPS (x86: BogoMIPS = 2 x the TSC clock); the per-core
// ceilings are scalar (one multiply and one add per cycle) and vector (two FMA pipes: of 4
// doubles on AVX2, and on AVX-512 as Zen 4 executes it, 16 flops per cycle; of 8 doubles on the
// EPYC Zen 5, family 26, whose AVX-512 datapath is full width, 32 flops per cycle).
import { readFileSync, writeFileSync } from "node:fs";
import { execSync } from "node:child_process";
import { cpus, totalmem } from "node:os";

const run = (cmd) => { try { return execSync(cmd, { encoding: "utf8", stdio: ["ignore", "pipe", "ignore"] }).trim(); } catch { return null; } };
const cpuinfo = readFileSync("/proc/cpuinfo", "utf8");
const field = (name) => new RegExp(`^${name}\\s*:\\s*(.*)$`, "m").exec(cpuinfo)?.[1]?.trim();
const ghz = Number(field("bogomips")) / 2000;
const flags = field("flags")?.split(/\s+/) ?? [];
const vector = flags.includes("avx512f") ? "AVX-512" : flags.includes("avx2") ? "AVX2" : "SSE2";
const fullWidth512 = vector === "AVX-512" && Number(field("cpu family")) >= 26;
const vectorFlopsPerCycle = fullWidth512 ? 32 : 16;
const machine = {
  cpu: `${field("model name")} (family ${field("cpu family")}, model ${field("model")})`,
  cores: cpus().length,
  memoryGiB: Math.round(totalmem() / 2 ** 30),
  ghz: Number(ghz.toFixed(2)),
  vector,
  peakGflops: { scalar: 2 * ghz, vector: vectorFlopsPerCycle * ghz },
  rustc: run("rustc -V"),
  node: process.version,
  chromium: run("/usr/bin/chromium --version"),
  date: new Date().toISOString().slice(0, 16).replace("T", " ") + " UTC",
};
writeFileSync(process.argv[2], JSON.stringify(machine, null, 2));
