// Stand-in for codemirror-json-schema's utils/markdown.js in the bundle: the
// same markdown-it renderer for schema descriptions, without the shiki code
// highlighter (megabytes of grammars and a WebAssembly regex engine for the
// code blocks that the job schema's descriptions never contain).
import md from 'markdown-it';

const renderer = md({ linkify: true, typographer: true });

export function renderMarkdown(markdown, inline = true) {
  return inline ? renderer.renderInline(markdown) : renderer.render(markdown);
}
