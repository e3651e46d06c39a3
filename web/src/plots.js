// Small line plots on a 2D canvas: one or two series against the frame index.
import { h } from './dom.js';

export function linePlot(title, unit, series) {
  const canvas = h('canvas', { width: 520, height: 200, role: 'img' });
  const all = series.flatMap((s) => s.values.filter((v) => Number.isFinite(v)));
  const summary = all.length ? `${title}: ${series.map((s) => `${s.label} min ${Math.min(...s.values.filter(Number.isFinite)).toFixed(2)}, max ${Math.max(...s.values.filter(Number.isFinite)).toFixed(2)} ${unit}`).join('; ')}` : `${title}: no data`;
  canvas.setAttribute('aria-label', summary);
  const g = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height, L = 48, B = 24, T = 8, R = 8;
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  if (all.length) {
    const n = Math.max(...series.map((s) => s.values.length));
    const hi = Math.max(...all) || 1, lo = Math.min(0, ...all);
    const X = (i) => L + ((W - L - R) * i) / Math.max(1, n - 1);
    const Y = (v) => H - B - ((H - B - T) * (v - lo)) / (hi - lo || 1);
    g.strokeStyle = '#999'; g.beginPath(); g.moveTo(L, T); g.lineTo(L, H - B); g.lineTo(W - R, H - B); g.stroke();
    g.fillStyle = '#333'; g.font = '12px sans-serif';
    g.fillText(hi.toPrecision(3), 2, T + 10); g.fillText(lo.toPrecision(3), 2, H - B); g.fillText('frame', W - 40, H - 6); g.fillText(String(n - 1), X(n - 1) - 10, H - 10);
    series.forEach((s, k) => {
      g.strokeStyle = s.color || ['#0b5fff', '#d9480f'][k % 2]; g.lineWidth = 2; g.beginPath();
      s.values.forEach((v, i) => { if (Number.isFinite(v)) (i ? g.lineTo(X(i), Y(v)) : g.moveTo(X(i), Y(v))); });
      g.stroke();
      g.fillStyle = g.strokeStyle; g.fillText(s.label, L + 8 + k * 150, T + 12);
    });
  }
  return h('figure.plot', {}, h('figcaption', {}, `${title} (${unit})`), canvas, h('p.state', {}, summary));
}

export function reportPlots(report) {
  const frames = report.frames || [];
  const unc = report.pose_uncertainty || [];
  return h('div.plots', {},
    linePlot('Inliers per frame', 'count', [{ label: 'inliers', values: frames.map((f) => f.inliers) }, { label: 'matches', values: frames.map((f) => f.matches) }]),
    linePlot('Reprojection error', 'px', [{ label: 'RMS', values: frames.map((f) => f.reprojection_error_px) }]),
    linePlot('Estimated uncertainty (1σ)', 'mm / deg', [{ label: 'translation mm', values: unc.map((u) => u.translation_mm) }, { label: 'rotation deg', values: unc.map((u) => u.rotation_deg) }]));
}
