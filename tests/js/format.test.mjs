// The viewer's number formatting (www/js/fetch.js): formatCount groups
// digits as toLocaleString('en-US') does, without setting up ICU (whose
// first call lay on the path to the first frame).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { formatCount, formatBytes } from '../../www/js/fetch.js';

test('formatCount: the grouping of toLocaleString("en-US") on integers of every length', () => {
  for (let digits = 1; digits <= 15; digits++) {
    for (const lead of [1, 4, 9]) {
      const n = lead * 10 ** (digits - 1) + (digits > 2 ? 37 : 0);
      assert.equal(formatCount(n), n.toLocaleString('en-US'), `${n}`);
      assert.equal(formatCount(-n), (-n).toLocaleString('en-US'), `${-n}`);
    }
  }
  assert.equal(formatCount(0), '0');
  assert.equal(formatCount(69451.8), '69,451');  // counts: the fraction is dropped
  assert.equal(formatCount(undefined), '0');
});

test('formatBytes: B, KB and MB', () => {
  assert.equal(formatBytes(512), '512 B');
  assert.equal(formatBytes(1536), '1.5 KB');
  assert.equal(formatBytes(3 * 1024 * 1024), '3.00 MB');
  assert.equal(formatBytes(NaN), '–');
});
