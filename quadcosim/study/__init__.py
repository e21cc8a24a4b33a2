"""The paper's study (`quadcosim reproduce`): its runs (`runs`), running them (`reproduce`), the analyses of their
records (`analysis`), and the report: findings, figures, rendering to Markdown and HTML (`format` for the numbers)."""
