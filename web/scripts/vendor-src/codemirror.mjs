// Entry of web/vendor/codemirror.esm.js (bundled by scripts/vendor.mjs):
// CodeMirror 6 and codemirror-json-schema (completion, hover, schema state).
// CodeMirror is a set of ES modules that import each other by bare names; the
// browser cannot resolve those without an import map (an inline script, which
// the page's CSP forbids), hence one bundled file.
export { EditorState, StateField, StateEffect, RangeSetBuilder, EditorSelection } from '@codemirror/state';
export {
  EditorView, keymap, lineNumbers, highlightActiveLine, highlightActiveLineGutter, Decoration, WidgetType,
  GutterMarker, gutter, drawSelection, hoverTooltip, ViewPlugin,
} from '@codemirror/view';
export { defaultKeymap, history, historyKeymap, indentWithTab } from '@codemirror/commands';
export {
  syntaxHighlighting, defaultHighlightStyle, bracketMatching, indentOnInput, foldGutter, foldKeymap,
} from '@codemirror/language';
export { autocompletion, completionKeymap, closeBrackets, closeBracketsKeymap, startCompletion } from '@codemirror/autocomplete';
export { json, jsonLanguage } from '@codemirror/lang-json';
export { jsonCompletion, jsonSchemaHover, stateExtensions, updateSchema } from 'codemirror-json-schema';
