// A tiny static file server for the browser tests: node's http module on
// 127.0.0.1 and a port the system picks. It serves one folder, read only,
// and remembers every request it answered.
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json',
  '.wasm': 'application/wasm',
  '.png': 'image/png',
  '.svg': 'image/svg+xml',
  '.txt': 'text/plain; charset=utf-8',
};

/** Starts serving root; resolves to { url, served: [{method, path, status}], close() }. */
export function startServer(root) {
  const base = fs.realpathSync(root);
  const served = [];
  const server = http.createServer((req, res) => {
    let status = 200;
    try {
      const url = new URL(req.url, 'http://127.0.0.1');
      let rel = decodeURIComponent(url.pathname);
      if (rel.endsWith('/')) rel += 'index.html';
      const file = path.resolve(base, '.' + rel);
      if (req.method !== 'GET' && req.method !== 'HEAD') {
        status = 405;
      } else if (file !== base && !file.startsWith(base + path.sep)) {
        status = 403;
      } else if (!fs.existsSync(file) || !fs.statSync(file).isFile()) {
        status = 404;
      }
      if (status !== 200) {
        res.writeHead(status, { 'content-type': 'text/plain' });
        res.end(`${status}\n`);
      } else {
        const body = fs.readFileSync(file);
        res.writeHead(200, {
          'content-type': TYPES[path.extname(file).toLowerCase()] || 'application/octet-stream',
          'content-length': body.length,
          'cache-control': 'no-store',
        });
        res.end(req.method === 'HEAD' ? undefined : body);
      }
    } catch (e) {
      status = 500;
      res.writeHead(500, { 'content-type': 'text/plain' });
      res.end(`500 ${e.message}\n`);
    }
    served.push({ method: req.method, path: req.url, status });
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(0, '127.0.0.1', () => {
      const { port } = server.address();
      resolve({
        url: `http://127.0.0.1:${port}/`,
        served,
        close: () => new Promise((r) => { server.closeAllConnections?.(); server.close(() => r()); }),
      });
    });
  });
}

// `node server.js DIR` serves DIR until interrupted (handy to look at the page by hand).
if (import.meta.url === `file://${process.argv[1]}`) {
  const srv = await startServer(process.argv[2] || '.');
  console.log(`serving ${process.argv[2] || '.'} at ${srv.url}`);
}
