// Launches Debian's Chromium through playwright-core (no browser download),
// headless, in a fresh profile, and opens pages that record every request.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

export const CHROMIUM = process.env.MESHMARK_CHROMIUM || '/usr/bin/chromium';

const FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

/** Resolves to { context, close() }; the profile folder is removed on close. */
export async function launch() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'meshmark-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: FLAGS,
    viewport: { width: 1200, height: 900 },
    deviceScaleFactor: 1,
    timeout: 60_000,
  });
  return {
    context,
    close: async () => {
      await context.close();
      fs.rmSync(profile, { recursive: true, force: true });
    },
  };
}

/**
 * Opens url in a new page. Every request the page makes is kept in
 * page.requests as { url, phase, resourceType }, where phase is the value of
 * page.phase when the request was made (the test sets it to 'after-load'
 * once the page says it is ready). Console errors and uncaught exceptions are
 * kept in page.problems.
 */
export async function openPage(context, url) {
  const page = await context.newPage();
  page.requests = [];
  page.problems = [];
  page.phase = 'loading';
  page.on('request', (req) => page.requests.push({ url: req.url(), phase: page.phase, resourceType: req.resourceType() }));
  page.on('pageerror', (err) => page.problems.push(`pageerror: ${err.message}`));
  page.on('console', (msg) => { if (msg.type() === 'error') page.problems.push(`console: ${msg.text()}`); });
  await page.goto(url, { waitUntil: 'load' });
  return page;
}

/** Waits until body[data-state] is one of states; returns the state. */
export async function waitForState(page, states, timeout = 120_000) {
  await page.waitForFunction(
    (wanted) => wanted.includes(document.body.dataset.state),
    states, { timeout, polling: 100 });
  return page.evaluate(() => document.body.dataset.state);
}
