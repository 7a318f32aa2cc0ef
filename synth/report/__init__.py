"""The per-design report: figures, certificates, the sampled loop and the contact test, as HTML and Markdown."""
