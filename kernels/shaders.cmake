# name, source, defines...
haptic_shader(matmul matmul.comp)
haptic_shader(matmul_f16w matmul.comp WEIGHT_F16)
haptic_shader(layernorm layernorm.comp)
haptic_shader(attention attention.comp)
haptic_shader(elementwise elementwise.comp)
haptic_shader(im2col_patch im2col_patch.comp)
haptic_shader(rot6d rot6d.comp)
haptic_shader(fma_peak fma_peak.comp)
