orders:
  source: csv
  csv: orders/wms-export.csv
layout:
  source: folder
  path: layouts/small
