# One image for every tankguard service; compose.yaml picks the service by its command.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1
WORKDIR /opt/tankguard
COPY pyproject.toml README.md ./
COPY src ./src
RUN pip install --no-cache-dir '.[fci]'

WORKDIR /data
ENTRYPOINT ["tankguard"]
