import { api, token } from '../api.js';
import { h, stateLine } from '../dom.js';

export function signinPage(main) {
  const input = h('input', { id: 'token', type: 'password', autocomplete: 'off', required: true, size: 40, placeholder: 'smk_…', 'aria-describedby': 'token-help' });
  const status = h('div', { 'aria-live': 'polite' });
  const form = h('form.card', {
    onsubmit: async (ev) => {
      ev.preventDefault();
      const t = input.value.trim();
      status.replaceChildren(stateLine('Checking the token…'));
      try {
        await api.get('/patients', { bearer: t });
        token.set(t);
        location.hash = '#/patients';
      } catch (e) {
        status.replaceChildren(stateLine(e.status === 401 ? 'That token is not valid for this server.' : e.message, 'error'));
      }
    },
  },
  h('label', { for: 'token' }, 'Clinic token'), ' ', input, ' ',
  h('button', { type: 'submit' }, 'Sign in'),
  h('p.state', { id: 'token-help' }, 'The token printed by ', h('code', {}, 'skinmap clinic add NAME'), '. It is kept for this browser tab only.'),
  status);
  main.replaceChildren(h('h1', {}, 'Sign in'), form);
  input.focus();
}
