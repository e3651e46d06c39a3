import { defineConfig } from 'vite';

// Relative asset paths so `skinmap serve --web web/dist` can serve the build from /.
export default defineConfig({
  base: './',
  build: { outDir: process.env.SKINMAP_WEB_OUT || 'dist', emptyOutDir: true, chunkSizeWarningLimit: 4000 },
  server: { proxy: { '/api': { target: 'http://127.0.0.1:8080', ws: true } } },
});
