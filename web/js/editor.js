// The submit form's editor: CodeMirror 6 with JSON highlighting, completion
// and hover documentation from the daemon's JSON Schema (codemirror-json-schema,
// GET /api/v1/schema/job), and the daemon's validation problems drawn in place:
// the field marked, the message at the end of its line, the line's gutter
// dotted.  The problems are placed by pointer.js and laid out per line by
// highlight.js (as before the editor); this module only turns that layout into
// CodeMirror decorations.

import {
  EditorState, StateField, StateEffect, RangeSetBuilder, EditorSelection,
  EditorView, keymap, lineNumbers, highlightActiveLine, highlightActiveLineGutter, Decoration, WidgetType,
  GutterMarker, gutter, drawSelection, hoverTooltip,
  defaultKeymap, history, historyKeymap, indentWithTab,
  syntaxHighlighting, defaultHighlightStyle, bracketMatching, indentOnInput,
  autocompletion, closeBrackets, closeBracketsKeymap, completionKeymap,
  json, jsonLanguage, jsonCompletion, jsonSchemaHover, stateExtensions, updateSchema,
} from '../vendor/codemirror.esm.js';
import { highlightLines } from './highlight.js';
import { schemaAt, schemaSummary } from './schema.js';

class NoteWidget extends WidgetType {
  constructor(text, line) { super(); this.text = text; this.line = line; }
  eq(o) { return o.text === this.text && o.line === this.line; }
  toDOM() {
    const s = document.createElement('span');
    s.className = 'cm-note';
    s.dataset.line = String(this.line);
    s.textContent = '◀ ' + this.text;
    return s;
  }
  ignoreEvent() { return true; }
}

class BadMarker extends GutterMarker {
  constructor(line) { super(); this.line = line; }
  eq(o) { return o.line === this.line; }
  toDOM() {
    const s = document.createElement('span');
    s.className = 'bad';
    s.dataset.line = String(this.line);
    s.title = 'this line has a problem';
    s.textContent = '●';
    return s;
  }
}

const setProblems = StateEffect.define();

/** Decorations and gutter markers of the current problems; mapped through edits until replaced. */
const problemField = StateField.define({
  create: () => ({ deco: Decoration.none, marks: new RangeSetBuilder().finish() }),
  update(value, tr) {
    for (const e of tr.effects) if (e.is(setProblems)) return e.value;
    if (!tr.docChanged) return value;
    return { deco: value.deco.map(tr.changes), marks: value.marks.map(tr.changes) };
  },
  provide: (f) => EditorView.decorations.from(f, (v) => v.deco),
});

/** Marks, line notes and gutter dots from highlight.js's per-line layout of the problems. */
function buildProblems(doc, placed) {
  const ranges = [];
  const bad = [];
  highlightLines(doc.toString(), placed).forEach((l) => {
    if (l.line > doc.lines) return;
    const line = doc.line(l.line);
    let off = line.from;
    for (const p of l.pieces) {
      if (p.mark && p.text.length) ranges.push(Decoration.mark({ class: p.mark === 'exact' ? 'cm-err' : 'cm-err inexact' }).range(off, off + p.text.length));
      off += p.text.length;
    }
    if (l.notes.length) {
      bad.push(l.line);
      ranges.push(Decoration.line({ class: 'cm-bad-line' }).range(line.from));
      ranges.push(Decoration.widget({ widget: new NoteWidget(l.notes.join(' · '), l.line), side: 1 }).range(line.to));
    }
  });
  const deco = Decoration.set(ranges, true);
  const b = new RangeSetBuilder();
  for (const n of bad) b.add(doc.line(n).from, doc.line(n).from, new BadMarker(n));
  return { deco, marks: b.finish() };
}

export class SpecEditor {
  /** parent: element; onChange(text) after each edit. */
  constructor(parent, { onChange = () => {}, label = 'Job specification (JSON)' } = {}) {
    this.onChange = onChange;
    this.view = new EditorView({
      parent,
      state: EditorState.create({
        doc: '',
        extensions: [
          lineNumbers(),
          gutter({ class: 'cm-errgutter', markers: (v) => v.state.field(problemField).marks }),
          highlightActiveLineGutter(),
          history(),
          drawSelection(),
          indentOnInput(),
          bracketMatching(),
          closeBrackets(),
          highlightActiveLine(),
          syntaxHighlighting(defaultHighlightStyle, { fallback: true }),
          json(),
          jsonLanguage.data.of({ autocomplete: jsonCompletion() }),
          autocompletion({ activateOnTyping: true }),
          // Hover: the description and rules from the raw schema at the cursor's pointer.
          hoverTooltip(jsonSchemaHover({
            getHoverTexts: (data) => {
              const s = (this.schema && schemaAt(this.schema, data.pointer)) || data.schema || {};
              return { message: s.description || null, typeInfo: `${data.pointer}: ${schemaSummary(s) || 'any'}` };
            },
          })),
          stateExtensions(),
          problemField,
          EditorState.tabSize.of(2),
          // Tab indents; Escape then Tab moves focus on (CodeMirror's own rule, so keyboard users are not trapped).
          keymap.of([...closeBracketsKeymap, ...defaultKeymap, ...historyKeymap, ...completionKeymap, indentWithTab]),
          EditorView.contentAttributes.of({ 'aria-label': label, spellcheck: 'false', autocapitalize: 'off', autocorrect: 'off' }),
          EditorView.updateListener.of((u) => { if (u.docChanged) this.onChange(this.value); }),
        ],
      }),
    });
  }

  get value() { return this.view.state.doc.toString(); }

  set value(text) {
    this.view.dispatch({ changes: { from: 0, to: this.view.state.doc.length, insert: String(text) } });
  }

  /** The JSON Schema for completion and hover. */
  setSchema(schema) { this.schema = schema; updateSchema(this.view, schema); }

  /** Draw the placed problems (pointer.js placeErrors / a syntax error). */
  setProblems(placed) {
    this.view.dispatch({ effects: setProblems.of(buildProblems(this.view.state.doc, placed || [])) });
  }

  /** Select a range and bring it into view. */
  select(start, end) {
    const len = this.view.state.doc.length;
    const a = Math.max(0, Math.min(len, start)), b = Math.max(a, Math.min(len, end));
    this.view.dispatch({ selection: EditorSelection.single(a, b), effects: EditorView.scrollIntoView(a, { y: 'center' }) });
    this.view.focus();
  }

  get selectedText() {
    const r = this.view.state.selection.main;
    return this.view.state.sliceDoc(r.from, r.to);
  }

  focus() { this.view.focus(); }
}
