// Parse every line of stdin with the Signal K project's NMEA 0183 parser, checksums validated;
// print one JSON array of {line, delta} or {line, error}. Usage: node sk_parse.js PARSER_PACKAGE_DIR
'use strict';
const Parser = require(process.argv[2]);
const parser = new Parser({ validateChecksum: true });
const lines = require('fs').readFileSync(0, 'utf8').split('\n').filter(Boolean);
const out = lines.map((line) => {
  try {
    return { line, delta: parser.parse(line) };
  } catch (e) {
    return { line, error: String((e && e.message) || e) };
  }
});
process.stdout.write(JSON.stringify(out));
