// Runs the Khronos glTF-Validator on each file named on the command line and prints one
// JSON line per file: {"file", "errors", "warnings", "messages": [{code, severity, pointer}]}
// (severity 0 = error, 1 = warning, 2 = information, 3 = hint). External resources are
// read relative to the file. Exit status 0 when every file was validated (whatever it
// contains), 1 when one could not be read.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const bytes = new Uint8Array(await readFile(file));
    const dir = path.dirname(file);
    const report = await validator.validateBytes(bytes, {
      uri: path.basename(file),
      maxIssues: 0,
      externalResourceFunction: (uri) =>
        readFile(path.join(dir, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
    });
    const messages = report.issues.messages.map((m) => ({
      code: m.code,
      severity: m.severity,
      pointer: m.pointer ?? null,
      message: m.message,
    }));
    console.log(
      JSON.stringify({
        file,
        errors: report.issues.numErrors,
        warnings: report.issues.numWarnings,
        messages,
      })
    );
  } catch (e) {
    failed = true;
    console.log(JSON.stringify({ file, failure: String(e) }));
  }
}
process.exit(failed ? 1 : 0);
