# ShaftLab service image: the API (`shaftlab serve`) and the job worker (`shaftlab worker`).
FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /srv/shaftlab
# README.m[d]: the package metadata reads it when present, and the glob lets the build work without it.
COPY pyproject.toml alembic.ini README.m[d] ./
COPY app ./app
COPY worker ./worker
COPY migrations ./migrations
COPY frontend ./frontend
COPY examples ./examples
RUN pip install . && useradd --create-home shaftlab && mkdir -p /data && chown shaftlab /data
USER shaftlab
ENV DATA_DIR=/data
EXPOSE 8000
CMD ["shaftlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
