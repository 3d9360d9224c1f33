"""The one HTML template of every report page (Jinja2, autoescaped): inline CSS, no script, no link to
anything outside the page but the relative links an index gives."""

from __future__ import annotations

__all__ = ["PAGE_TEMPLATE"]

PAGE_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="parapose {{ version }}">
<title>{{ page.title }}</title>
<style>
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 1.5em auto; max-width: 75em;
       padding: 0 1em; color: #1d1d1d; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }
h3 { font-size: 1.05em; margin: 1em 0 0.3em; }
.meta { color: #555; font-size: 0.9em; }
table { border-collapse: collapse; margin: 0.4em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f0f0f0; }
td:first-child, th:first-child { text-align: left; }
tr.reference td { color: #6a4c00; background: #fff8e5; font-style: italic; }
table.facts td { text-align: left; }
table.facts td:first-child { font-weight: bold; background: #f7f7f7; }
figure { margin: 0.6em 0 1.2em; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.9em; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
.status { padding: 0.5em 0.8em; border-radius: 4px; font-weight: bold; display: inline-block; }
.status.ok { background: #e3f4e6; color: #1b5e20; }
.status.fail { background: #fde7e7; color: #a01010; }
ul.links li { margin: 0.2em 0; }
</style>
</head>
<body>
<h1>{{ page.title }}</h1>
{% if page.subtitle %}<p>{{ page.subtitle }}</p>{% endif %}
{% if page.status %}
<p class="status {{ 'ok' if page.status_ok else 'fail' }}">{{ page.status }}</p>
{% endif %}
<p class="meta">written {{ written }} by parapose {{ version }}
{%- if command %}: <code>{{ command }}</code>{% endif %}</p>
{% for section in page.sections %}
<section>
<h2>{{ section.heading }}</h2>
{% for block in section.blocks %}
{% if block.kind == "text" %}<p>{{ block.text }}</p>
{% elif block.kind == "facts" %}
<table class="facts">
{% for key, value in block.rows %}<tr><td>{{ key }}</td><td>{{ value }}</td></tr>
{% endfor %}
</table>
{% elif block.kind == "table" %}
{% if block.title %}<h3>{{ block.title }}</h3>{% endif %}
<table>
<thead><tr>{% for cell in block.header %}<th>{{ cell }}</th>{% endfor %}</tr></thead>
<tbody>
{% for row in block.rows %}
<tr{% if loop.index0 >= block.rows|length - block.reference_rows %} class="reference"{% endif %}>
{%- for cell in row %}<td>{{ cell }}</td>{% endfor %}</tr>
{% endfor %}
</tbody>
</table>
{% elif block.kind == "figure" %}
<figure><img src="data:image/png;base64,{{ block.png_base64 }}" alt="{{ block.caption }}"
 width="{{ block.width_px }}" height="{{ block.height_px }}">
<figcaption>{{ block.caption }}</figcaption></figure>
{% elif block.kind == "code" %}
{% if block.title %}<h3>{{ block.title }}</h3>{% endif %}
<pre>{{ block.text }}</pre>
{% elif block.kind == "links" %}
<ul class="links">
{% for href, label, note in block.links %}
<li><a href="{{ href }}">{{ label }}</a>{% if note %} — {{ note }}{% endif %}</li>
{% endfor %}
</ul>
{% endif %}
{% endfor %}
</section>
{% endfor %}
</body>
</html>
"""
