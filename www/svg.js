// A recorder with the part of the CanvasRenderingContext2D interface that render.js uses, which
// writes SVG instead of pixels: the picture download draws the same view as the canvas, as vectors.
const ARC_SEGMENTS = 48;

const escape = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
const num = (v) => (Math.round(v * 100) / 100).toString();

export class SvgContext {
  constructor(width, height) {
    this.width = width;
    this.height = height;
    this.fillStyle = "#000";
    this.strokeStyle = "#000";
    this.lineWidth = 1;
    this.globalAlpha = 1;
    this.font = "12px sans-serif";
    this.textAlign = "left";
    this.dash = [];
    this.path = "";
    this.parts = [];
  }

  beginPath() { this.path = ""; }
  moveTo(x, y) { this.path += `M${num(x)} ${num(y)}`; }
  lineTo(x, y) { this.path += `L${num(x)} ${num(y)}`; }
  closePath() { this.path += "Z"; }

  arc(cx, cy, r, start, end) {
    for (let i = 0; i <= ARC_SEGMENTS; i++) {
      const a = start + ((end - start) * i) / ARC_SEGMENTS;
      const [x, y] = [cx + r * Math.cos(a), cy + r * Math.sin(a)];
      if (i === 0 && this.path === "") this.moveTo(x, y);
      else this.lineTo(x, y);
    }
  }

  setLineDash(dash) { this.dash = dash; }

  opacity() {
    return this.globalAlpha < 1 ? ` opacity="${num(this.globalAlpha)}"` : "";
  }

  fill() {
    this.parts.push(`<path d="${this.path}" fill="${this.fillStyle}"${this.opacity()}/>`);
  }

  stroke() {
    const dash = this.dash.length ? ` stroke-dasharray="${this.dash.join(" ")}"` : "";
    this.parts.push(`<path d="${this.path}" fill="none" stroke="${this.strokeStyle}" stroke-width="${num(this.lineWidth)}"${dash}${this.opacity()}/>`);
  }

  fillRect(x, y, w, h) {
    this.parts.push(`<rect x="${num(x)}" y="${num(y)}" width="${num(w)}" height="${num(h)}" fill="${this.fillStyle}"${this.opacity()}/>`);
  }

  strokeRect(x, y, w, h) {
    this.parts.push(`<rect x="${num(x)}" y="${num(y)}" width="${num(w)}" height="${num(h)}" fill="none" stroke="${this.strokeStyle}" stroke-width="${num(this.lineWidth)}"/>`);
  }

  fillText(text, x, y) {
    const anchor = { left: "start", center: "middle", right: "end" }[this.textAlign] ?? "start";
    const size = /(\d+(?:\.\d+)?)px/.exec(this.font)?.[1] ?? "12";
    this.parts.push(`<text x="${num(x)}" y="${num(y)}" font-family="system-ui, sans-serif" font-size="${size}" text-anchor="${anchor}" fill="${this.fillStyle}">${escape(text)}</text>`);
  }

  /** The SVG document. */
  toString() {
    return `<svg xmlns="http://www.w3.org/2000/svg" width="${this.width}" height="${this.height}" viewBox="0 0 ${this.width} ${this.height}">\n${this.parts.join("\n")}\n</svg>\n`;
  }
}
