# Production image: uvicorn serving api.app:app as a non-root user.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY planner ./planner
COPY robots ./robots
COPY api ./api
# the install that tests/api/test_server.py::test_docker_install_command_in_a_fresh_venv repeats
# (there with --no-compile: the byte-compiled dependencies only speed up the image's start)
RUN pip install --no-cache-dir . && useradd --create-home --uid 10001 planner
USER planner
WORKDIR /home/planner
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=60s --retries=3 \
    CMD python -c "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz').status != 200)"
CMD ["uvicorn", "api.app:app", "--host", "0.0.0.0", "--port", "8000"]
